"""Animation of a run: MP4 (ffmpeg shipped by imageio-ffmpeg) or GIF (Pillow).

Each frame draws the scene layers of :mod:`flockform.plots.scene` (desired
circle, α-edges, agents, failed agents, leader, and any layer a feature
registers) with the time and N in the title. The view is centred on the
leader, so it follows the leader when it moves; its size covers the circle and
the alive agents, zooming out at once and in smoothly.

A 3-D run (``agents.dim = 3``) is drawn in 3-D instead: each frame holds a 3-D
view, whose camera turns 50° about z over the animation, and the
x–y, x–z and y–z projections (:func:`flockform.plots.three_d.draw_frame_3d`),
all showing one cube that follows the leader (:func:`follow_cubes`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterator

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .scenario.config import ScenarioConfig
from .io.atomic import atomic_path
from .plots.scene import Scene, draw_scene, view_limits
from .trajectory import Trajectory
from .errors import InputError

__all__ = ["ANIMATION_FORMATS", "frame_indices", "follow_views", "follow_cubes", "render_frames", "write_animation"]

#: Supported formats (the file suffix picks one).
ANIMATION_FORMATS: tuple[str, ...] = ("mp4", "gif")


def frame_indices(n_recorded: int, max_frames: int) -> np.ndarray:
    """Evenly spaced recorded-frame indices, first and last included, at most ``max_frames``.

    Used by the animation and by the report's viewer.

    Parameters
    ----------
    n_recorded : int
    max_frames : int

    Returns
    -------
    ndarray of int, shape (min(n_recorded, max_frames),), strictly increasing
    """
    if n_recorded < 1:
        raise InputError(f"the trajectory has no frames; got n_recorded={n_recorded}")
    if max_frames < 2:
        raise InputError(f"max_frames must be >= 2; got {max_frames}")
    if n_recorded <= max_frames:
        return np.arange(n_recorded)
    return np.unique(np.round(np.linspace(0, n_recorded - 1, max_frames)).astype(int))


def follow_views(scene: Scene, indices: np.ndarray, shrink: float = 0.97) -> np.ndarray:
    """Square views ``(centre_x, centre_y, half_width)`` per animation frame, shape (F, 3).

    Centred on the leader; the half width is the :func:`~flockform.plots.scene.view_limits`
    reach, grown at once but shrunk by at most a factor ``shrink`` per frame.

    Parameters
    ----------
    scene : Scene
    indices : np.ndarray
    shrink : float, optional
    """
    if not 0 < shrink <= 1:
        raise InputError(f"shrink must be in (0, 1]; got {shrink}")
    views = np.array([view_limits(scene, int(k)) for k in indices])
    for f in range(1, len(views)):
        views[f, 2] = max(views[f, 2], shrink * views[f - 1, 2])
    return views


def follow_cubes(scene: Scene, indices: np.ndarray, shrink: float = 0.97, margin: float = 1.35) -> np.ndarray:
    """Cubes ``(centre_x, centre_y, centre_z, half_width)`` per animation frame of a 3-D run, shape (F, 4).

    Centred on the leader; the half width covers the desired circle (d_L) and
    every alive agent in all three coordinates, times ``margin``, grown at once
    but shrunk by at most a factor ``shrink`` per frame (as :func:`follow_views`).

    Parameters
    ----------
    scene : Scene
        A run whose trajectory has shape (T, 1, N, 3).
    indices : np.ndarray
        Recorded frames, shape (F,).
    shrink : float, optional
    margin : float, optional
    """
    if not 0 < shrink <= 1:
        raise InputError(f"shrink must be in (0, 1]; got {shrink}")
    traj = scene.traj
    cubes = np.empty((len(indices), 4))
    for f, k in enumerate(indices):
        centre = traj.leader_q[k]
        rel = np.abs(traj.q[k, 0, traj.alive[k, 0]] - centre)
        reach = max(float(traj.d_L[k, 0]), float(rel.max()) if rel.size else 0.0)
        cubes[f, :3], cubes[f, 3] = centre, margin * reach
    for f in range(1, len(cubes)):
        cubes[f, 3] = max(cubes[f, 3], shrink * cubes[f - 1, 3])
    return cubes


def _title(traj: Trajectory, k: int) -> str:
    """Time, N of eq. 8 and the alive agents (of a subset: the alive recorded ones, and "K of N agents recorded")."""
    head = f"t = {traj.t[k]:6.1f} s    N = {int(traj.n_agents[k, 0])}    alive = {int(traj.alive[k, 0].sum())}"
    return f"{head}    ({traj.subset_note})" if traj.is_subset else head


def _render_frames_3d(scene: Scene, indices: np.ndarray, width_px: int, progress: Callable[[int, int], None] | None) -> Iterator[np.ndarray]:
    """The frames of a 3-D run: 3-D view (top left) and the three projections, one cube that follows the leader."""
    from .plots.three_d import draw_frame_3d

    dpi = 100
    fig = Figure(figsize=(width_px / dpi, width_px / dpi), dpi=dpi)
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.07, top=0.9, wspace=0.3, hspace=0.35)
    canvas = FigureCanvasAgg(fig)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    projections = [fig.add_subplot(2, 2, j) for j in (2, 3, 4)]
    cubes = follow_cubes(scene, indices)
    n = len(indices)
    for f, (k, cube) in enumerate(zip(indices, cubes)):
        for ax in (ax3, *projections):
            ax.cla()
        ax3.view_init(elev=25.0, azim=-70.0 + 50.0 * f / max(n - 1, 1))
        draw_frame_3d(ax3, projections, scene, int(k), cube[:3], float(cube[3]))
        ax3.zaxis.set_major_locator(MaxNLocator(4))
        for ax in (ax3, *projections):
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.tick_params(labelsize=8)
        fig.suptitle(_title(scene.traj, int(k)))
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
        if progress is not None:
            progress(f + 1, n)


def render_frames(scene: Scene, indices: np.ndarray, width_px: int = 640, progress: Callable[[int, int], None] | None = None) -> Iterator[np.ndarray]:
    """Yield RGB frames of shape (width_px, width_px, 3), dtype uint8, one per index.

    A 2-D run is drawn as a plan view (the scene layers); a 3-D run as a 3-D
    view and its three projections (see the module docstring).
    ``progress(frame, n_frames)`` is called after each frame.

    Parameters
    ----------
    scene : Scene
    indices : np.ndarray
    width_px : int, optional
    progress : Callable[[int, int], None], optional
    """
    if width_px < 64 or width_px % 16:
        raise InputError(f"width_px must be a multiple of 16 and >= 64 (video codecs need it); got {width_px}")
    if scene.traj.q.shape[-1] == 3:
        yield from _render_frames_3d(scene, indices, width_px, progress)
        return
    dpi = 100
    fig = Figure(figsize=(width_px / dpi, width_px / dpi), dpi=dpi)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.1, top=0.93)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(5))
    views = follow_views(scene, indices)
    traj = scene.traj
    for f, (k, (cx, cy, half)) in enumerate(zip(indices, views)):
        before = set(ax.get_children())
        draw_scene(ax, scene, int(k))
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        ax.set_title(_title(traj, int(k)), y=1.01)
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
        for artist in set(ax.get_children()) - before:
            artist.remove()
        if progress is not None:
            progress(f + 1, len(indices))


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: int, width_px: int) -> None:
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(path), (width_px, width_px), fps=fps, codec="libx264", pix_fmt_out="yuv420p", quality=7, macro_block_size=16, ffmpeg_log_level="error"
    )
    writer.send(None)
    try:
        for frame in frames:
            writer.send(np.ascontiguousarray(frame).tobytes())
    finally:
        writer.close()


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: int) -> None:
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.FASTOCTREE) for f in frames]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=max(20, round(1000 / fps)), loop=0)


def write_animation(
    path: str | Path,
    traj: Trajectory,
    config: ScenarioConfig | None = None,
    member: int = 0,
    fps: int = 20,
    max_frames: int = 300,
    width_px: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write the animation of batch member ``member`` to ``path`` (``.mp4`` or ``.gif``), atomically.

    With ``config.simulation.record_agents = k`` it draws agents ``0 … k−1``
    (what ``trajectory.nc`` keeps) and says "k of N agents recorded" in each title.

    Parameters
    ----------
    path : str or Path
        Output file; its suffix picks the format.
    traj : Trajectory
    config : ScenarioConfig, optional
        Used by layers that need it (failure mode, features, ``simulation.record_agents``).
    member : int
    fps : int
        Frames per second of the video, 1–60.
    max_frames : int
        At most this many frames, evenly spaced over the run.
    width_px : int, optional
        Frame side in pixels; default 640 (MP4) or 480 (GIF), and 800 (MP4)
        or 640 (GIF) for a 3-D run, whose frame holds four panels.
    progress : callable, optional
        ``progress(frame, n_frames)``.

    Returns
    -------
    Path
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ANIMATION_FORMATS:
        raise InputError(f"animation file must end in one of {['.' + f for f in ANIMATION_FORMATS]}; got {path.name!r}")
    if not 1 <= fps <= 60:
        raise InputError(f"fps must be in [1, 60]; got {fps}")
    if config is not None:
        traj = traj.recorded(config.simulation.record_agents)
    scene = Scene.of(traj, config, member=member)
    if width_px is None:
        three_d = scene.traj.q.shape[-1] == 3
        width_px = (800 if three_d else 640) if fmt == "mp4" else (640 if three_d else 480)
    frames = render_frames(scene, frame_indices(len(scene.traj.t), max_frames), width_px, progress)
    with atomic_path(path) as tmp:
        if fmt == "mp4":
            _write_mp4(tmp, frames, fps, width_px)
        else:
            _write_gif(tmp, frames, fps)
    return path
