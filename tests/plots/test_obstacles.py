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
    """d′ = 0.6 d follows d(t) with spacing = "current" and stays at the first d with "nominal" (reading 3, docs/readings.md)."""
    traj = scaling_run.trajectory
    assert np.ptp(traj.spacing[:, 0]) > 0  # the run expands before 80 s, so the two readings differ
    cfg = scaling_run.config.model_copy(update={"obstacles": scaling_run.config.obstacles.model_copy(update={"spacing": spacing})})
    _, ax = new_figure()
    FIGURES["obstacle_clearance"].draw(ax, Scene(traj, cfg))
    (line,) = [ln for ln in ax.lines if ln.get_label() == "d′(t)"]
    expected = 0.6 * (traj.spacing[:, 0] if spacing == "current" else np.full(len(traj.t), 2 * np.sin(np.pi / 12) * 5.0))
    np.testing.assert_allclose(line.get_ydata(), expected)


def test_clip_line_to_box_by_hand():
    from flockform.plots.obstacles import clip_line_to_box

    lo, hi = np.array([-2.0, -1.0]), np.array([4.0, 3.0])
    # the horizontal line y = 1 crosses the box from x = -2 to x = 4
    seg = clip_line_to_box(np.array([0.0, 1.0]), np.array([1.0, 0.0]), lo, hi)
    np.testing.assert_allclose(sorted(seg[:, 0]), [-2.0, 4.0])
    np.testing.assert_allclose(seg[:, 1], [1.0, 1.0])
    # the diagonal x = y through the origin enters at (-1, -1) and leaves at (3, 3)
    seg = clip_line_to_box(np.zeros(2), np.array([1.0, 1.0]), lo, hi)
    np.testing.assert_allclose(seg, [[-1.0, -1.0], [3.0, 3.0]])
    assert clip_line_to_box(np.array([0.0, 5.0]), np.array([1.0, 0.0]), lo, hi) is None  # above the box
    assert clip_line_to_box(np.array([9.0, 0.0]), np.array([1.0, 1.0]), lo, hi) is None  # passes beside it


def test_walls_stay_within_the_data_limits_of_every_figure(tmp_path):
    """The corridor's walls are drawn clipped: the axes span the run, not the ±1000 of an unclipped line."""
    from flockform.plots.obstacles import scene_box

    res = run_scenario("obstacles-corridor", seeds=[0], overrides={"simulation.t_final": 30.0})
    scene = Scene(res.trajectory, res.config)
    lo, hi = scene_box(scene)
    for name in ("trajectories", "final_formation"):
        fig, ax = new_figure(FIGURES[name].size)
        FIGURES[name].draw(ax, scene)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        span = max(hi - lo)
        assert x0 >= lo[0] - span and x1 <= hi[0] + span and y0 >= lo[1] - span and y1 <= hi[1] + span, (name, ax.get_xlim(), ax.get_ylim())
        walls = [ln for ln in ax.get_lines() if ln.get_linewidth() == 3]
        assert len(walls) == 2 and sorted(round(float(ln.get_ydata()[0]), 6) for ln in walls) == [-9.0, 9.0]
    paths = write_figures(tmp_path, res.trajectory, res.config, [0], formats=("png",))
    assert {"trajectories.png", "obstacle_clearance.png"} <= {p.name for p in paths}
