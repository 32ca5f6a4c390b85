"""Figures and animation: valid non-empty files, the extension API, α-edges, leader-following views."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st
from PIL import Image

from flockform import run_scenario
from flockform.animation import follow_views, frame_indices, render_frames, write_animation
from flockform.params import BatchParams, ControllerParams, ShapeParams
from flockform.plots import FIGURES, SCENE_LAYERS, Layer, Scene, register_figure, register_layer, write_figures
from flockform.plots.scene import alpha_edges, draw_scene
from flockform.trajectory import Trajectory

PNG = b"\x89PNG\r\n\x1a\n"
SHORT_MOVING = {
    "simulation.t_final": 3.0,
    "leader.t0": 0.5,
    "leader.velocity": [2.0, 1.0],
    "failures.count": 2,
    "failures.window": [0.5, 2.5],
    "failures.min_separation": 0.5,
}


@pytest.fixture(scope="module")
def result():
    return run_scenario("polygon-failures", overrides=SHORT_MOVING)


def test_every_figure_is_a_valid_png_and_pdf(tmp_path, result):
    paths = write_figures(tmp_path, result.trajectory, result.config, result.seeds)
    applicable = [n for n, spec in FIGURES.items() if spec.applies is None or spec.applies(result.config)]
    assert {p.name for p in paths} == {f"{n}.{ext}" for n in applicable for ext in ("png", "pdf")}
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG if p.suffix == ".png" else data[:5] == b"%PDF-"
        assert data.rstrip().endswith(b"%%EOF") if p.suffix == ".pdf" else len(data) > 5000
    with Image.open(tmp_path / "trajectories.png") as im:
        im.verify()
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


def test_several_seeds_get_one_file_each(tmp_path):
    res = run_scenario("polygon-failures", seeds=[2, 9], overrides={"simulation.t_final": 0.5})
    paths = write_figures(tmp_path, res.trajectory, res.config, res.seeds, formats=["png"], names=["final_formation"])
    assert [p.name for p in paths] == ["final_formation_seed2.png", "final_formation_seed9.png"]
    assert paths[0].read_bytes() != paths[1].read_bytes()


def test_unknown_figure_name_is_rejected(tmp_path, result):
    with pytest.raises(ValueError, match="unknown figure"):
        write_figures(tmp_path, result.trajectory, names=["nope"])


def test_registered_figure_and_layer_are_drawn_everywhere(tmp_path, result):
    calls = []

    def draw_marker(ax, scene, k):
        calls.append(k)
        ax.plot([0.0], [0.0], "s")

    def extra(ax, scene):
        ax.plot(scene.traj.t, scene.traj.d_L[:, 0])

    register_layer(Layer("test-marker", draw_marker), before="agents")
    register_figure("extra", extra)
    register_figure("never", extra, applies=lambda cfg: False)
    try:
        names = [layer.name for layer in SCENE_LAYERS]
        assert names.index("test-marker") == names.index("agents") - 1
        paths = write_figures(tmp_path, result.trajectory, result.config, names=["extra", "never", "trajectories", "final_formation"], formats=["png"])
        assert (tmp_path / "extra.png") in paths and not (tmp_path / "never.png").exists()
        n_frames = len(result.trajectory.t)
        assert calls == [n_frames - 1, n_frames - 1]  # trajectories and snapshot, at the final frame
        list(render_frames(Scene.of(result.trajectory, result.config), np.array([0, 5]), width_px=128))
        assert calls[-2:] == [0, 5]
    finally:
        SCENE_LAYERS[:] = [layer for layer in SCENE_LAYERS if layer.name != "test-marker"]
        FIGURES.pop("extra")
        FIGURES.pop("never")


def test_register_layer_rejects_unknown_anchor():
    with pytest.raises(ValueError, match="before must name a registered layer"):
        register_layer(Layer("x", lambda ax, s, k: None), before="no-such-layer")


def _line_trajectory(x: list[float], spacing: float, kappa: float, alive: list[bool]) -> Trajectory:
    n = len(x)
    q = np.zeros((1, 1, n, 2))
    q[0, 0, :, 0] = x
    params = BatchParams.from_params(ControllerParams(shape=ShapeParams(kappa=kappa)))
    return Trajectory(
        t=np.zeros(1), q=q, p=np.zeros_like(q), alive=np.array([[alive]]), leader_q=np.zeros((1, 2)), leader_p=np.zeros((1, 2)),
        d_L=np.full((1, 1), 5.0), spacing=np.full((1, 1), spacing), n_agents=np.full((1, 1), n), params=params, dt=0.1, stride=1,
    )


def test_alpha_edges_follow_eq1_range():
    # r = κ d = 1.2: pairs closer than 1.2 are neighbours, failed agents are not
    traj = _line_trajectory([0.0, 1.0, 2.1, 3.0, 3.5], spacing=1.0, kappa=1.2, alive=[True, True, True, True, False])
    assert alpha_edges(Scene(traj), 0).tolist() == [[0, 1], [1, 2], [2, 3]]
    traj = _line_trajectory([0.0, 1.0, 2.1, 3.0, 3.5], spacing=1.0, kappa=1.05, alive=[True] * 5)
    assert alpha_edges(Scene(traj), 0).tolist() == [[0, 1], [2, 3], [3, 4]]


@given(st.integers(1, 5000), st.integers(2, 400))
def test_frame_indices_span_the_run(n, max_frames):
    idx = frame_indices(n, max_frames)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert len(idx) <= max_frames + 1 and np.all(np.diff(idx) > 0)


def test_views_follow_the_moving_leader(result):
    scene = Scene.of(result.trajectory, result.config)
    idx = frame_indices(len(scene.traj.t), 10)
    views = follow_views(scene, idx)
    np.testing.assert_allclose(views[:, :2], scene.traj.leader_q[idx, :2])
    assert scene.traj.leader_q[idx[-1], 0] > 1.0  # the leader did move
    assert np.all(views[:, 2] >= scene.traj.d_L[idx, 0])
    assert np.all(views[1:, 2] >= 0.97 * views[:-1, 2] - 1e-12)


def test_frames_are_rgb_and_not_blank(result):
    frames = list(render_frames(Scene.of(result.trajectory, result.config), np.array([0, 10, 30]), width_px=160))
    assert len(frames) == 3
    for f in frames:
        assert f.shape == (160, 160, 3) and f.dtype == np.uint8 and f.std() > 5
    assert not np.array_equal(frames[0], frames[-1])


@pytest.mark.parametrize("suffix, magic", [(".mp4", b"ftyp"), (".gif", b"GIF89a")])
def test_animation_files_are_valid(tmp_path, result, suffix, magic):
    ticks = []
    path = write_animation(tmp_path / f"a{suffix}", result.trajectory, result.config, max_frames=8, width_px=160, progress=lambda f, n: ticks.append((f, n)))
    data = path.read_bytes()
    assert magic in data[:12] and len(data) > 1000
    assert ticks[-1][0] == ticks[-1][1] == len(frame_indices(len(result.trajectory.t), 8))
    if suffix == ".gif":
        with Image.open(path) as im:
            assert im.n_frames == ticks[-1][1] and im.size == (160, 160)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


@pytest.mark.parametrize("kwargs, message", [({"fps": 0}, "fps must be in"), ({"width_px": 100}, "multiple of 16")])
def test_animation_rejects_bad_arguments(tmp_path, result, kwargs, message):
    with pytest.raises(ValueError, match=message):
        write_animation(tmp_path / "a.mp4", result.trajectory, **kwargs)
    with pytest.raises(ValueError, match="must end in one of"):
        write_animation(tmp_path / "a.avi", result.trajectory)


def test_draw_scene_marks_failed_agents(result):
    from matplotlib.figure import Figure

    traj = result.trajectory
    k = len(traj.t) - 1
    n_failed = int((~traj.alive[k, 0]).sum())
    assert n_failed == 2
    ax = Figure().add_subplot()
    draw_scene(ax, Scene.of(traj, result.config), k)
    failed = [c for c in ax.collections if c.get_label() == "failed agents"]
    assert len(failed) == 1 and len(failed[0].get_offsets()) == n_failed


def test_figures_of_a_huge_swarm_draw_a_sample_and_say_so(tmp_path, monkeypatch):
    import flockform.plots as plots
    from flockform.params import BatchParams, ControllerParams
    from flockform.trajectory import Trajectory

    monkeypatch.setattr(plots, "FIGURE_MAX_AGENTS", 50)
    T, N = 3, 400
    rng = np.random.default_rng(0)
    q = rng.normal(0.0, 5.0, (T, 1, N, 2))
    traj = Trajectory(
        t=np.arange(T) * 0.1, q=q, p=np.zeros_like(q), alive=np.ones((T, 1, N), dtype=bool), leader_q=np.zeros((T, 2)),
        leader_p=np.zeros((T, 2)), d_L=np.full((T, 1), 5.0), spacing=np.full((T, 1), 0.1), n_agents=np.full((T, 1), N),
        params=BatchParams.from_params(ControllerParams(), batch=1), dt=0.1, stride=1,
    )
    sample = plots.figure_sample(N, 50)
    assert sample.size == 50 and sample[0] == 0 and sample[-1] == N - 1 and np.all(np.diff(sample) > 0)
    assert plots.figure_sample(50, 50) is None
    titles = {}
    real_save = plots.save_figure

    def spy(fig, stem, formats):
        titles[stem.name] = fig.axes[0].get_title()
        return real_save(fig, stem, formats)

    monkeypatch.setattr(plots, "save_figure", spy)
    plots.write_figures(tmp_path, traj, formats=("png",))
    assert "50 of 400 agents shown" in titles["trajectories"]
    assert "50 of 400 agents shown" in titles["final_formation"]
    assert "agents shown" not in titles["rmse"]  # computed from every agent


def test_figures_of_a_subset_run_say_k_of_n_recorded(tmp_path, monkeypatch):
    """record_agents = 60 of 80, figures sample 20: titles say both; spacing and rmse use every agent while running."""
    import flockform.plots as plots

    monkeypatch.setattr(plots, "FIGURE_MAX_AGENTS", 20)
    N = 80
    res = run_scenario("polygon-failures", overrides={"agents.n": N, "failures.count": 0, "simulation.t_final": 0.3, "shape.d_L": 30.0})
    cfg = res.config.model_copy(update={"simulation": res.config.simulation.model_copy(update={"record_agents": 60})})
    drawn = {}
    real_draw = {name: spec.draw for name, spec in plots.FIGURES.items()}
    for name in ("trajectories", "spacing"):
        monkeypatch.setitem(plots.FIGURES, name, plots.FigureSpec(
            lambda ax, sc, name=name: (drawn.__setitem__(name, sc.traj), real_draw[name](ax, sc))[1], plots.FIGURES[name].size))
    titles = {}
    real_save = plots.save_figure
    monkeypatch.setattr(plots, "save_figure", lambda fig, stem, formats: titles.__setitem__(stem.name, fig.axes[0].get_title()) or real_save(fig, stem, formats))
    plots.write_figures(tmp_path, res.trajectory, cfg, formats=("png",))
    assert "60 of 80 agents recorded (simulation.record_agents); 20 of 60 recorded agents shown" in titles["trajectories"]
    assert "recorded" not in titles["rmse"] and "recorded" not in titles["spacing"]
    assert drawn["spacing"].q.shape[2] == N and not drawn["spacing"].is_subset  # every agent
    assert drawn["trajectories"].held_agents.max() < 60 and drawn["trajectories"].q.shape[2] == 20
    sub = res.trajectory.recorded(60)  # what a run directory holds
    paths = plots.write_figures(tmp_path / "back", sub, cfg, formats=("png",))
    assert {p.stem for p in paths} == {"trajectories", "leader_distances", "final_formation"}
    with pytest.raises(ValueError, match="the rmse figure needs every agent"):
        plots.write_figures(tmp_path / "back", sub, cfg, formats=("png",), names=["rmse"])


# ---------------------------------------------------------------- 3-D animation


@pytest.fixture(scope="module")
def result_3d():
    return run_scenario("formation-3d", overrides={"simulation.t_final": 4.0})


def _mirror_z(traj: Trajectory) -> Trajectory:
    """The same run mirrored in z: every x–y projection is unchanged."""
    from dataclasses import replace

    flip = np.array([1.0, 1.0, -1.0])
    return replace(traj, q=traj.q * flip, p=traj.p * flip, leader_q=traj.leader_q * flip, leader_p=traj.leader_p * flip, leader_p_tracked=traj.leader_p_tracked * flip)


def _xy(traj: Trajectory) -> Trajectory:
    """The x–y projection of a 3-D run, as a 2-D trajectory."""
    from dataclasses import replace

    return replace(traj, q=traj.q[..., :2], p=traj.p[..., :2], leader_q=traj.leader_q[..., :2], leader_p=traj.leader_p[..., :2], leader_p_tracked=traj.leader_p_tracked[..., :2])


def test_3d_frames_show_the_third_coordinate(result_3d):
    traj, cfg = result_3d.trajectory, result_3d.config
    idx = np.array([0, len(traj.t) - 1])
    frames = list(render_frames(Scene.of(traj, cfg), idx, width_px=320))
    mirrored = list(render_frames(Scene.of(_mirror_z(traj), cfg), idx, width_px=320))
    assert all(f.shape == (320, 320, 3) and f.dtype == np.uint8 and f.std() > 5 for f in frames)
    # z changes the 3-D frames ...
    assert all(not np.array_equal(a, b) for a, b in zip(frames, mirrored))
    # ... but not an x–y plan view (the premise: a projection-only animation would fail the line above)
    plan = list(render_frames(Scene.of(_xy(traj), None), idx, width_px=320))
    plan_mirrored = list(render_frames(Scene.of(_xy(_mirror_z(traj)), None), idx, width_px=320))
    assert all(np.array_equal(a, b) for a, b in zip(plan, plan_mirrored))
    assert not any(np.array_equal(a, b) for a, b in zip(frames, plan))


@pytest.mark.parametrize("suffix, magic", [(".mp4", b"ftyp"), (".gif", b"GIF89a")])
def test_3d_animation_files_are_valid(tmp_path, result_3d, suffix, magic):
    path = write_animation(tmp_path / f"a{suffix}", result_3d.trajectory, result_3d.config, max_frames=4, width_px=320)
    data = path.read_bytes()
    assert magic in data[:12] and len(data) > 1000
    if suffix == ".gif":
        with Image.open(path) as im:
            assert im.n_frames == 4 and im.size == (320, 320)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_cubes_follow_the_leader_and_hold_every_agent(result_3d):
    from flockform.animation import follow_cubes

    scene = Scene.of(result_3d.trajectory, result_3d.config)
    idx = frame_indices(len(scene.traj.t), 6)
    cubes = follow_cubes(scene, idx)
    np.testing.assert_allclose(cubes[:, :3], scene.traj.leader_q[idx])
    rel = np.abs(scene.traj.q[idx, 0] - scene.traj.leader_q[idx, None, :]).max(axis=(1, 2))
    assert np.all(cubes[:, 3] >= np.maximum(rel, scene.traj.d_L[idx, 0]) - 1e-12)
    assert np.all(cubes[1:, 3] >= 0.97 * cubes[:-1, 3] - 1e-12)


def test_plane_in_cube_by_hand():
    from flockform.plots.three_d import plane_in_cube

    square = plane_in_cube(np.zeros(3), np.array([0.0, 0.0, 2.0]), np.zeros(3), 1.0)
    assert sorted(map(tuple, square.round(12))) == [(-1, -1, 0), (-1, 1, 0), (1, -1, 0), (1, 1, 0)]
    # consecutive corners share a side of the square (ordered around it), side 2
    np.testing.assert_allclose(np.linalg.norm(np.roll(square, 1, axis=0) - square, axis=1), 2.0)
    # x + y + z = 0 cuts the cube [-1, 1]^3 in a regular hexagon of side sqrt(2)
    hexagon = plane_in_cube(np.zeros(3), np.ones(3), np.zeros(3), 1.0)
    assert hexagon.shape == (6, 3)
    np.testing.assert_allclose(hexagon.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.roll(hexagon, 1, axis=0) - hexagon, axis=1), np.sqrt(2.0))
    assert plane_in_cube(np.array([0.0, 0.0, 5.0]), np.array([0.0, 0.0, 1.0]), np.zeros(3), 1.0) is None


def test_animation_of_a_subset_says_k_of_n_recorded(result):
    from flockform.animation import _title

    sub = result.trajectory.recorded(3)
    alive = int(sub.alive[-1, 0].sum())
    assert _title(sub, -1).endswith(f"alive = {alive}    (3 of {result.trajectory.q.shape[2]} agents recorded)")
    assert "recorded" not in _title(result.trajectory, -1)
