"""Obstacle figures: registered for obstacle runs only, drawn from a short run, obstacle layer on plan views."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.patches import Circle

from flockform.plots import FIGURES, Scene, new_figure, write_figures
from flockform.plots.obstacles import plot_layout
from flockform.plots.scene import SCENE_LAYERS, draw_scene
from flockform.scenario.runner import run_scenario
from flockform.scenario.builtin import get_config

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def scaling_run():
    return run_scenario("size-scaling", seeds=[0], overrides={"simulation.t_final": 80.0})


def test_obstacle_figures_apply_only_to_obstacle_runs():
    assert FIGURES["obstacle_clearance"].applies(get_config("obstacles-moving-leader"))
    assert FIGURES["radius_events"].applies(get_config("size-scaling"))
    assert not FIGURES["obstacle_clearance"].applies(get_config("polygon-failures"))
    assert not FIGURES["radius_events"].applies(None)


def test_obstacle_figures_are_written(tmp_path, scaling_run):
    paths = write_figures(tmp_path, scaling_run.trajectory, scaling_run.config, [0], formats=("png",), names=["obstacle_clearance", "radius_events", "trajectories"])
    assert sorted(p.name for p in paths) == ["obstacle_clearance.png", "radius_events.png", "trajectories.png"]
    assert all(p.read_bytes()[:8] == PNG for p in paths)


def test_obstacle_layer_draws_moving_obstacles_where_they_are(scaling_run):
    cfg = scaling_run.config.model_copy(
        update={"obstacles": scaling_run.config.obstacles.model_copy(update={"circles": [type(scaling_run.config.obstacles.circles[0]).model_validate({"radius": 1.0, "path": {"times": [0.0, 80.0], "points": [[50.0, 0.0], [50.0, 40.0]]}})]})}
    )
    scene = Scene(scaling_run.trajectory, cfg)
    k = len(scaling_run.trajectory.t) // 2
    _, ax = new_figure()
    draw_scene(ax, scene, k, [layer for layer in SCENE_LAYERS if layer.name == "obstacles"])
    centres = [p.center for p in ax.patches if isinstance(p, Circle)]
    assert centres and np.allclose(centres[0], (50.0, 40.0 * scaling_run.trajectory.t[k] / 80.0))


def test_layout_figure_shows_every_obstacle():
    cfg = get_config("obstacles-moving-leader")
    _, ax = new_figure()
    plot_layout(ax, cfg)
    filled = [p for p in ax.patches if isinstance(p, Circle) and p.get_fill()]
    assert sorted(round(p.radius, 6) for p in filled) == sorted(c.radius for c in cfg.obstacles.circles)


@pytest.mark.parametrize("spacing", ["current", "nominal"])
def test_clearance_figure_draws_d_prime_as_the_beta_term_uses_it(scaling_run, spacing):
    """d′ = 0.6 d follows d(t) with spacing = "current" and stays at the first d with "nominal" (DESIGN §3)."""
    traj = scaling_run.trajectory
    assert np.ptp(traj.spacing[:, 0]) > 0  # the run expands before 80 s, so the two readings differ
    cfg = scaling_run.config.model_copy(update={"obstacles": scaling_run.config.obstacles.model_copy(update={"spacing": spacing})})
    _, ax = new_figure()
    FIGURES["obstacle_clearance"].draw(ax, Scene(traj, cfg))
    (line,) = [ln for ln in ax.lines if ln.get_label() == "d′(t)"]
    expected = 0.6 * (traj.spacing[:, 0] if spacing == "current" else np.full(len(traj.t), 2 * np.sin(np.pi / 12) * 5.0))
    np.testing.assert_allclose(line.get_ydata(), expected)
