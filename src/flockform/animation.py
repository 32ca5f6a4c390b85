"""Animation of a run: MP4 (ffmpeg shipped by imageio-ffmpeg) or GIF (Pillow).

Each frame draws the scene layers of :mod:`flockform.plots.scene` (desired
circle, α-edges, agents, failed agents, leader, and any layer a feature
registers) with the time and N in the title. The view is centred on the
leader, so it follows the leader when it moves; its size covers the circle and
the alive agents, zooming out at once and in smoothly.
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

__all__ = ["ANIMATION_FORMATS", "frame_indices", "follow_views", "render_frames", "write_animation"]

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


def render_frames(scene: Scene, indices: np.ndarray, width_px: int = 640, progress: Callable[[int, int], None] | None = None) -> Iterator[np.ndarray]:
    """Yield RGB frames of shape (width_px, width_px, 3), dtype uint8, one per index.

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
        ax.set_title(f"t = {traj.t[k]:6.1f} s    N = {int(traj.n_agents[k, 0])}    alive = {int(traj.alive[k, 0].sum())}", y=1.01)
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

    Parameters
    ----------
    path : str or Path
        Output file; its suffix picks the format.
    traj : Trajectory
    config : ScenarioConfig, optional
        Used by layers that need it (failure mode, features).
    member : int
    fps : int
        Frames per second of the video, 1–60.
    max_frames : int
        At most this many frames, evenly spaced over the run.
    width_px : int, optional
        Frame side in pixels; default 640 (MP4) or 480 (GIF).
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
    width_px = width_px or (640 if fmt == "mp4" else 480)
    scene = Scene.of(traj, config, member=member)
    frames = render_frames(scene, frame_indices(len(scene.traj.t), max_frames), width_px, progress)
    with atomic_path(path) as tmp:
        if fmt == "mp4":
            _write_mp4(tmp, frames, fps, width_px)
        else:
            _write_gif(tmp, frames, fps)
    return path
