"""Matplotlib helpers shared by the report's experiments (Agg backend, no display).

Each helper draws into a given ``Axes``; :func:`render` turns a finished figure
into PNG and PDF bytes.
"""

from __future__ import annotations

import io
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure as MplFigure  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..geometry import interaction_range  # noqa: E402
from ..metrics import adjacent_distances, leader_distances, pairwise_distances  # noqa: E402
from ..trajectory import Trajectory  # noqa: E402
from .model import Figure  # noqa: E402

__all__ = [
    "new_figure", "render", "formation_snapshot", "adjacent_distance_panel", "leader_distance_panel",
    "min_distance_panel", "frame_at", "paper_layout",
]


def new_figure(width: float, height: float) -> MplFigure:
    """A figure of ``width`` × ``height`` inches, not registered with pyplot's state."""
    return MplFigure(figsize=(width, height), layout="constrained")


def render(fig: MplFigure, name: str, caption: str, dpi: int = 110) -> Figure:
    """PNG and PDF bytes of ``fig`` as a report :class:`~flockform.report.model.Figure`."""
    png, pdf = io.BytesIO(), io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi)
    fig.savefig(pdf, format="pdf")
    plt.close(fig)
    return Figure(name=name, caption=caption, png=png.getvalue(), pdf=pdf.getvalue())


def frame_at(traj: Trajectory, time_s: float) -> int:
    """Index of the last recorded frame at or before ``time_s`` (0 if none)."""
    return int(max(np.searchsorted(traj.t, time_s + 1e-9, side="right") - 1, 0))


def formation_snapshot(ax: Axes, traj: Trajectory, frame: int, b: int = 0, trail: int = 80, obstacles: Sequence[dict] = ()) -> None:
    """Agents of member ``b`` at ``frame``: trails, α-edges (distance < κ d), the desired circle, failed agents (×).

    ``obstacles`` are static circles ``{"x", "y", "R", "range"}`` (filled, with the
    interaction range dashed).
    """
    for o in obstacles:
        ax.add_patch(Circle((o["x"], o["y"]), o["R"], color="0.55"))
        ax.add_patch(Circle((o["x"], o["y"]), o["range"], fill=False, ls=":", color="0.55"))
    q = traj.q[:, b, :, :2]
    alive = traj.alive[frame, b]
    lead = traj.leader_q[:, :2]
    start = max(frame - trail, 0)
    ax.plot(q[start : frame + 1, :, 0], q[start : frame + 1, :, 1], color="tab:blue", alpha=0.25, lw=0.8)
    ax.plot(lead[: frame + 1, 0], lead[: frame + 1, 1], color="k", lw=0.8, ls=":")
    r = float(interaction_range(traj.spacing[frame, b], traj.params.kappa[b]))
    pts = q[frame]
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    i, j = np.nonzero(np.triu((dist < r) & alive[:, None] & alive[None], k=1))
    for a, c in zip(i, j):
        ax.plot(pts[[a, c], 0], pts[[a, c], 1], color="tab:blue", lw=0.7)
    circle = Circle(lead[frame], traj.d_L[frame, b], fill=False, ls="--", color="tab:green")
    ax.add_patch(circle)
    ax.scatter(pts[alive, 0], pts[alive, 1], s=18, color="tab:blue", zorder=3)
    ax.scatter(pts[~alive, 0], pts[~alive, 1], s=30, marker="x", color="tab:red", zorder=3)
    ax.scatter(*lead[frame], s=25, color="k", zorder=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"t = {traj.t[frame]:.1f} s, N = {int(alive.sum())}", fontsize=9)
    ax.tick_params(labelsize=7)


def _leader_broadcast(traj: Trajectory) -> np.ndarray:
    return np.broadcast_to(traj.leader_q[:, None, :], traj.q.shape[:2] + (traj.q.shape[-1],))


def adjacent_distance_panel(ax: Axes, traj: Trajectory, b: int = 0) -> None:
    """Angular-neighbour distances of member ``b`` over time against the desired d(t) of eq. 8."""
    adj = adjacent_distances(traj.q, traj.alive, "angular", _leader_broadcast(traj))[:, b]
    ax.plot(traj.t, adj, lw=0.8)
    ax.plot(traj.t, traj.spacing[:, b], color="k", lw=1.5, ls="--", label="desired d(t), eq. 8")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("adjacent distance")
    ax.legend(fontsize=7)


def leader_distance_panel(ax: Axes, traj: Trajectory, b: int = 0) -> None:
    """Agent–leader distances of member ``b`` over time against d_L(t)."""
    dl = leader_distances(traj.q, _leader_broadcast(traj), traj.alive)[:, b]
    ax.plot(traj.t, dl, lw=0.8)
    ax.plot(traj.t, traj.d_L[:, b], color="k", lw=1.5, ls="--", label="desired d_L(t)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance to leader")
    ax.legend(fontsize=7)


def min_distance_panel(ax: Axes, traj: Trajectory, b: int = 0, reference: float | None = None) -> None:
    """Smallest distance between two alive agents of member ``b`` at each frame (optionally a reference line)."""
    dmin = pairwise_distances(traj.q[:, b], traj.alive[:, b]).min(axis=(-2, -1))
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
) -> Figure:
    """The two-row layout of the paper's Figs. 7–10: four snapshots on top; the rest of the snapshots
    and the ``wide`` panels ``(title, draw(ax))`` share the bottom row. Panels are lettered (a), (b), …

    Parameters
    ----------
    traj : Trajectory
        A batch of one (``traj.member(b)``).
    snapshot_times : sequence of float
        4 or 5 times [s]; each shows the last frame at or before it.
    """
    n_snap = len(snapshot_times)
    if not 4 <= n_snap <= 5 or not wide:
        raise ValueError(f"paper_layout needs 4 or 5 snapshots and at least one wide panel; got {n_snap} and {len(wide)}")
    fig = new_figure(12.0, 6.0)
    top, bottom = fig.subfigures(2, 1)
    letters = iter("abcdefghij")
    snap_axes = list(top.subplots(1, 4))
    ratios = ([2.0] if n_snap == 5 else []) + [(6.0 if n_snap == 5 else 8.0) / len(wide)] * len(wide)
    low = list(np.atleast_1d(bottom.subplots(1, len(ratios), width_ratios=ratios)))
    if n_snap == 5:
        snap_axes.append(low.pop(0))
    for ax, time_s in zip(snap_axes, snapshot_times):
        formation_snapshot(ax, traj, frame_at(traj, time_s), obstacles=obstacles)
        ax.set_title(f"({next(letters)}) " + ax.get_title(), fontsize=9)
    for ax, (title, draw) in zip(low, wide):
        draw(ax)
        ax.set_title(f"({next(letters)}) {title}", fontsize=9)
    return render(fig, name, caption)
