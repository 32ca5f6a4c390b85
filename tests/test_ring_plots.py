"""Figure functions of the multi-circle formation draw what they claim."""

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flockform import run_scenario  # noqa: E402
from flockform.ring_plots import (  # noqa: E402
    plot_action_functions,
    plot_ring_adjacent_distances,
    plot_ring_formation,
    plot_ring_leader_distances,
)


@pytest.fixture(scope="module")
def short_run():
    return run_scenario("multi-circle-triangle", seeds=[0, 1], overrides={"simulation.t_final": 30.0})


def test_fig4_action_has_zeros_at_the_radii_and_jumps_at_kappa_radii():
    fig, (a, b) = plt.subplots(1, 2)
    plot_action_functions(a, b)
    x, y = a.lines[0].get_data()
    jumps = x[1:][np.abs(np.diff(y)) > 0.05]
    np.testing.assert_allclose(jumps, [6.0, 12.0, 18.0, 24.0], atol=0.02)  # κ d_Li with κ = 1.2
    for r in (5, 10, 15, 20, 25):
        k = np.argmin(np.abs(x - r))
        assert abs(y[k]) < 0.05
    xp, yp = b.lines[0].get_data()
    assert yp[np.argmin(np.abs(xp - 5.0))] == pytest.approx(0.0, abs=1e-3)
    plt.close(fig)


def test_fig11_panels_draw_every_agent(short_run):
    fig, axes = plt.subplots(1, 3)
    plot_ring_formation(short_run.trajectory, short_run.config, axes[0], member=1)
    plot_ring_leader_distances(short_run.trajectory, short_run.config, axes[1], member=1)
    plot_ring_adjacent_distances(short_run.trajectory, short_run.config, axes[2], member=1)
    points = sum(len(c.get_offsets()) for c in axes[0].collections) - 1  # minus the leader marker
    assert points == 58
    agent_lines = [ln for ln in axes[1].lines if len(ln.get_xdata()) == len(short_run.trajectory.t)]
    assert len(agent_lines) == 58
    assert agent_lines[0].get_xdata()[-1] == pytest.approx(30.0)
    plt.close(fig)
