"""Figure panels of the report, in the paper's layouts (Agg backend, no display).

Formation snapshots and distance plots reuse :mod:`flockform.plots` (the scene
layers and distance figures of ``flockform run``); this module adds trails,
static obstacles, the paper's two-row layout and :func:`render`, which turns a
finished figure into PNG and PDF bytes.
"""

from __future__ import annotations

import io
from typing import Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure as MplFigure
from matplotlib.patches import Circle

from ..metrics.formation import pairwise_distances
from ..plots.distances import plot_leader_distances, plot_spacing
from ..plots.scene import SCENE_LAYERS, Scene, draw_scene
from ..trajectory import Trajectory
from .model import Figure
from ..errors import InputError

__all__ = [
    "new_figure", "render", "formation_snapshot", "adjacent_distance_panel", "leader_distance_panel",
    "min_distance_panel", "frame_at", "paper_layout",
]


def new_figure(width: float, height: float) -> MplFigure:
    """A figure of ``width`` × ``height`` inches, not registered with pyplot's state.

    Parameters
    ----------
    width : float
    height : float
    """
    return MplFigure(figsize=(width, height), layout="constrained")


def render(fig: MplFigure, name: str, caption: str, dpi: int = 110) -> Figure:
    """PNG and PDF bytes of ``fig`` as a report :class:`~flockform.report.model.Figure`.

    Parameters
    ----------
    fig : MplFigure
    name : str
    caption : str
    dpi : int, optional
    """
    png, pdf = io.BytesIO(), io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi)
    fig.savefig(pdf, format="pdf")
    return Figure(name=name, caption=caption, png=png.getvalue(), pdf=pdf.getvalue())


def frame_at(traj: Trajectory, time_s: float) -> int:
    """Index of the last recorded frame at or before ``time_s`` (0 if none).

    Parameters
    ----------
    traj : Trajectory
    time_s : float
    """
    return int(max(np.searchsorted(traj.t, time_s + 1e-9, side="right") - 1, 0))


def formation_snapshot(ax: Axes, traj: Trajectory, frame: int, config=None, trail: int = 80, obstacles: Sequence[dict] = ()) -> None:
    """Member 0 of ``traj`` at ``frame``: trails, then the scene layers of :mod:`flockform.plots.scene`
    (desired circle, α-edges, agents, failed agents ×, leader).

    ``obstacles`` are static circles ``{"x", "y", "R", "range"}`` (filled, with the interaction range
    dotted), drawn unless a feature registered its own ``obstacles`` scene layer.

    Parameters
    ----------
    ax : Axes
    traj : Trajectory
    frame : int
    config : , optional
    trail : int, optional
    obstacles : Sequence[dict], optional
    """
    if not any(layer.name == "obstacles" for layer in SCENE_LAYERS):
        for o in obstacles:
            ax.add_patch(Circle((o["x"], o["y"]), o["R"], color="0.55"))
            ax.add_patch(Circle((o["x"], o["y"]), o["range"], fill=False, ls=":", color="0.55"))
    start = max(frame - trail, 0)
    q = traj.q[start : frame + 1, 0, :, :2]
    ax.plot(q[..., 0], q[..., 1], color="tab:blue", alpha=0.25, lw=0.8)
    ax.plot(traj.leader_q[: frame + 1, 0], traj.leader_q[: frame + 1, 1], color="k", lw=0.8, ls=":")
    draw_scene(ax, Scene(traj, config), frame)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_title(f"t = {traj.t[frame]:.1f} s, N = {int(traj.alive[frame, 0].sum())}", fontsize=9)
    ax.tick_params(labelsize=7)


def _compact(ax: Axes) -> None:
    """Drop the per-agent legend of the small panels; keep axis labels short."""
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    ax.xaxis.label.set_fontsize(8)
    ax.yaxis.label.set_fontsize(8)


def adjacent_distance_panel(ax: Axes, traj: Trajectory, config=None) -> None:
    """The N shortest inter-agent distances of member 0 against the desired d(t) (:func:`flockform.plots.distances.plot_spacing`).

    Parameters
    ----------
    ax : Axes
    traj : Trajectory
    config : , optional
    """
    plot_spacing(ax, Scene(traj, config))
    ax.legend(fontsize=7, loc="upper right")


def leader_distance_panel(ax: Axes, traj: Trajectory, config=None) -> None:
    """Agent–leader distances of member 0 against d_L(t) (:func:`flockform.plots.distances.plot_leader_distances`).

    Parameters
    ----------
    ax : Axes
    traj : Trajectory
    config : , optional
    """
    plot_leader_distances(ax, Scene(traj, config))
    _compact(ax)


def min_distance_panel(ax: Axes, traj: Trajectory, reference: float | None = None) -> None:
    """Smallest distance between two alive agents of member 0 at each frame (optionally a reference line).

    Parameters
    ----------
    ax : Axes
    traj : Trajectory
    reference : float, optional
    """
    dmin = pairwise_distances(traj.q[:, 0], traj.alive[:, 0]).min(axis=(-2, -1))
    ax.plot(traj.t, dmin, lw=1.0)
    if reference is not None:
        ax.axhline(reference, color="tab:red", ls=":", lw=1.0, label=f"paper: {reference:g}")
        ax.legend(fontsize=7)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("smallest distance")


def paper_layout(
    traj: Trajectory,
    snapshot_times: Sequence[float],
    wide: Sequence[tuple[str, Callable[[Axes], None]]],
    name: str,
    caption: str,
    obstacles: Sequence[dict] = (),
    config=None,
) -> Figure:
    """The two-row layout of the paper's Figs. 7–10: four snapshots on top; the rest of the snapshots
    and the ``wide`` panels ``(title, draw(ax))`` share the bottom row. Panels are lettered (a), (b), …

    Parameters
    ----------
    traj : Trajectory
        A batch of one (``traj.member(b)``).
    snapshot_times : sequence of float
        4 or 5 times [s]; each shows the last frame at or before it.
    wide : sequence of (str, callable)
        The bottom-row panels, ``(title, draw(ax))``; at least one.
    name : str
        The figure's name in the report.
    caption : str
    obstacles : sequence of dict, optional
        Obstacles drawn in every snapshot.
    config : ScenarioConfig, optional
        The run's config, for the plan-view layers that read it.
    """
    n_snap = len(snapshot_times)
    if not 4 <= n_snap <= 5 or not wide:
        raise InputError(f"paper_layout needs 4 or 5 snapshots and at least one wide panel; got {n_snap} and {len(wide)}")
    fig = new_figure(12.0, 6.0)
    top, bottom = fig.subfigures(2, 1)
    letters = iter("abcdefghij")
    snap_axes = list(top.subplots(1, 4))
    ratios = ([2.0] if n_snap == 5 else []) + [(6.0 if n_snap == 5 else 8.0) / len(wide)] * len(wide)
    low = list(np.atleast_1d(bottom.subplots(1, len(ratios), width_ratios=ratios)))
    if n_snap == 5:
        snap_axes.append(low.pop(0))
    for ax, time_s in zip(snap_axes, snapshot_times):
        formation_snapshot(ax, traj, frame_at(traj, time_s), config, obstacles=obstacles)
        ax.set_title(f"({next(letters)}) " + ax.get_title(), fontsize=9)
    for ax, (title, draw) in zip(low, wide):
        draw(ax)
        ax.set_title(f"({next(letters)}) {title}", fontsize=9)
    return render(fig, name, caption)
