"""Matplotlib helpers shared by the report's experiments (Agg backend, no display).

Each helper draws into a given ``Axes``; :func:`render` turns a finished figure
into PNG and PDF bytes.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure as MplFigure  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..geometry import interaction_range  # noqa: E402
from ..metrics import adjacent_distances, leader_distances  # noqa: E402
from ..trajectory import Trajectory  # noqa: E402
from .model import Figure  # noqa: E402

__all__ = ["new_figure", "render", "formation_snapshot", "adjacent_distance_panel", "leader_distance_panel", "frame_at"]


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


def formation_snapshot(ax: Axes, traj: Trajectory, frame: int, b: int = 0, trail: int = 80) -> None:
    """Agents of member ``b`` at ``frame``: trails, α-edges (distance < κ d), the desired circle, failed agents (×)."""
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
    ax.set_ylabel("distance between adjacent agents")
    ax.legend(fontsize=7)


def leader_distance_panel(ax: Axes, traj: Trajectory, b: int = 0) -> None:
    """Agent–leader distances of member ``b`` over time against d_L(t)."""
    dl = leader_distances(traj.q, _leader_broadcast(traj), traj.alive)[:, b]
    ax.plot(traj.t, dl, lw=0.8)
    ax.plot(traj.t, traj.d_L[:, b], color="k", lw=1.5, ls="--", label="desired d_L(t)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance to the leader")
    ax.legend(fontsize=7)
