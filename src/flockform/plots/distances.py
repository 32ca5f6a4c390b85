"""Time-series figures of the formation errors (Fig. 7f–g and the RMSE of both errors).

Desired values are drawn from the recorded series ``d_L(t)`` and ``d(t)``,
so steps from failures (eq. 8 update) or size scaling appear as steps.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes

from ..metrics.formation import adjacent_distances, distance_rmse, leader_distances
from .base import DESIRED_STYLE, agent_colors, mark_failures
from .scene import Scene

__all__ = ["plot_leader_distances", "plot_spacing", "plot_rmse"]

#: At most this many curves in :func:`plot_spacing` (ranks evenly spaced beyond).
_MAX_CURVES = 2000
#: Beyond this many agents the legend names no single agent.
_MAX_LABELS = 100


def plot_leader_distances(ax: Axes, scene: Scene) -> None:
    """‖q_i − q_r‖ of every alive agent over time, and the desired d_L(t).

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj = scene.traj
    dist = leader_distances(traj.q[:, 0], traj.leader_q, traj.alive[:, 0])
    colors = agent_colors(dist.shape[1])
    labelled = dist.shape[1] <= _MAX_LABELS
    for i in range(dist.shape[1]):
        ax.plot(traj.t, dist[:, i], color=colors[i], linewidth=1.0, label=f"agent {i}" if labelled else None)
    if not labelled:
        ax.plot([], [], color=colors[0], linewidth=1.0, label=f"{dist.shape[1]} agents")
    ax.step(traj.t, traj.d_L[:, 0], where="post", label="desired $d_L$", **DESIRED_STYLE)
    mark_failures(ax, traj)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance to leader")
    ax.set_title("Agent–leader distances")
    ax.legend(fontsize="x-small", ncol=2, loc="upper right")


def plot_spacing(ax: Axes, scene: Scene) -> None:
    """The N shortest inter-agent distances (N = agents alive) against the desired d(t) of eq. 8.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj = scene.traj
    traj.require_whole_swarm("the spacing figure")
    adj = adjacent_distances(traj.q[:, 0], traj.alive[:, 0], "shortest")
    shown = np.unique(np.linspace(0, adj.shape[1] - 1, min(adj.shape[1], _MAX_CURVES)).round().astype(int))
    ax.plot(traj.t, adj[:, shown], color="tab:blue", linewidth=0.9, alpha=0.7)
    label = "N shortest distances" if shown.size == adj.shape[1] else f"{shown.size} of the N = {adj.shape[1]} shortest distances (evenly spaced ranks)"
    ax.plot([], [], color="tab:blue", label=label)
    ax.step(traj.t, traj.spacing[:, 0], where="post", label="desired d(t), eq. 8", **DESIRED_STYLE)
    mark_failures(ax, traj)
    finite = adj[np.isfinite(adj)]
    top = max(float(np.percentile(finite, 99)) if finite.size else 0.0, float(traj.spacing.max())) * 1.15
    ax.set_ylim(0.0, top)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("inter-agent distance")
    ax.set_title("Shortest inter-agent distances and desired d(t)")
    ax.legend(fontsize="small", loc="upper right")


def plot_rmse(ax: Axes, scene: Scene) -> None:
    """RMSE over alive agents of ‖q_i − q_r‖ − d_L and of the adjacent distance − d (angular rule).

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj = scene.traj
    lead, spac = distance_rmse(traj, rule="angular")
    floor = 1e-12
    ax.semilogy(traj.t, np.maximum(lead[:, 0], floor), label="leader distance RMSE", color="tab:red")
    ax.semilogy(traj.t, np.maximum(spac[:, 0], floor), label="adjacent distance RMSE", color="tab:green")
    mark_failures(ax, traj)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"RMSE (floored at {floor:g})")
    ax.set_title("RMSE of both distance errors")
    ax.legend(fontsize="small", loc="upper right")
