"""Figure functions of the multi-circle formation draw what they claim."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from flockform import run_scenario
from flockform.cli import main
from flockform.plots import FIGURES, Scene, write_figures
from flockform.plots.scene import SCENE_LAYERS
from flockform.plots.rings_axes import (
    plot_action_functions,
    plot_ring_adjacent_distances,
    plot_ring_formation,
    plot_ring_leader_distances,
)
from flockform.scenario.builtin import get_config


@pytest.fixture(scope="module")
def short_run():
    return run_scenario("multi-circle-triangle", seeds=[0, 1], overrides={"simulation.t_final": 30.0})


def test_fig4_action_has_zeros_at_the_radii_and_jumps_at_kappa_radii():
    a, b = Figure().subplots(1, 2)
    plot_action_functions(a, b)
    x, y = a.lines[0].get_data()
    jumps = x[1:][np.abs(np.diff(y)) > 0.05]
    np.testing.assert_allclose(jumps, [6.0, 12.0, 18.0, 24.0], atol=0.02)  # κ d_Li with κ = 1.2
    for r in (5, 10, 15, 20, 25):
        k = np.argmin(np.abs(x - r))
        assert abs(y[k]) < 0.05
    xp, yp = b.lines[0].get_data()
    assert yp[np.argmin(np.abs(xp - 5.0))] == pytest.approx(0.0, abs=1e-3)


def test_fig11_panels_draw_every_agent(short_run):
    axes = Figure().subplots(1, 3)
    plot_ring_formation(short_run.trajectory, short_run.config, axes[0], member=1)
    plot_ring_leader_distances(short_run.trajectory, short_run.config, axes[1], member=1)
    plot_ring_adjacent_distances(short_run.trajectory, short_run.config, axes[2], member=1)
    points = sum(len(c.get_offsets()) for c in axes[0].collections) - 1  # minus the leader marker
    assert points == 58
    agent_lines = [ln for ln in axes[1].lines if len(ln.get_xdata()) == len(short_run.trajectory.t)]
    assert len(agent_lines) == 58
    assert agent_lines[0].get_xdata()[-1] == pytest.approx(30.0)


def test_ring_runs_get_ring_figures_instead_of_single_circle_distances(short_run, tmp_path):
    ring_cfg, plain_cfg = short_run.config, get_config("polygon-failures")
    for name in ("ring_formation", "ring_leader_distances", "ring_adjacent_distances"):
        assert FIGURES[name].applies(ring_cfg) and not FIGURES[name].applies(plain_cfg)
    for name in ("leader_distances", "spacing", "rmse"):
        assert not FIGURES[name].applies(ring_cfg) and FIGURES[name].applies(plain_cfg)
    paths = write_figures(tmp_path, short_run.trajectory.member(0), ring_cfg, [0], formats=("png",), names=["ring_formation", "spacing"])
    assert [p.name for p in paths] == ["ring_formation.png"]


def test_plan_view_layer_draws_every_planned_ring(short_run):
    ax = Figure().add_subplot()
    layer = next(lay for lay in SCENE_LAYERS if lay.name == "planned-rings")
    layer.draw(ax, Scene.of(short_run.trajectory, short_run.config, member=0), -1)
    radii = sorted(p.get_radius() for p in ax.patches)
    np.testing.assert_allclose(radii, [5.0, 15.3696, 24.9362, 35.9237], atol=1e-4)


def test_plot_ring_functions_cli(tmp_path, capsys):
    assert main(["plot-ring-functions", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig4_multicircle.png").stat().st_size > 0
    assert main(["plot-ring-functions", "--out", str(tmp_path), "--radii", "5,5.5", "--kappa", "1.2"]) == 2
    assert "cut-off" in capsys.readouterr().err


@pytest.mark.parametrize("radii", ["5,inf", "5,nan", "nan,5"])
def test_plot_ring_functions_rejects_non_finite_radii(radii, tmp_path, capsys):
    assert main(["plot-ring-functions", "--out", str(tmp_path), "--radii", radii]) == 2
    err = capsys.readouterr().err
    assert f"--radii must list at least two increasing positive finite radii; got {radii!r}" in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_plot_ring_functions_uncreatable_out_exits_2(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    assert main(["plot-ring-functions", "--out", str(blocker / "sub")]) == 2
    assert f"--out {blocker / 'sub'}: cannot create the directory" in capsys.readouterr().err
