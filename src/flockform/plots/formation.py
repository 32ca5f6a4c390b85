"""Plan-view figures: the agents' paths over the whole run, and the final formation."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes

from .base import DESIRED_STYLE, agent_colors
from .scene import SCENE_LAYERS, Scene, draw_scene, view_limits

__all__ = ["plot_trajectories", "plot_final_formation"]


def _legend(ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="best", fontsize="small", framealpha=0.8)


def plot_trajectories(ax: Axes, scene: Scene) -> None:
    """Each agent's path (until it fails), the leader's path, the desired circle and failed agents.

    The scene layers with ``on_paths`` (circle, agents, failed agents, leader
    and any registered feature layers) are drawn at the final frame.
    """
    traj = scene.traj
    q = traj.q[:, 0, :, :2]
    alive = traj.alive[:, 0]
    colors = agent_colors(q.shape[1])
    for i in range(q.shape[1]):
        path = np.where(alive[:, i, None], q[:, i], np.nan)
        ax.plot(path[:, 0], path[:, 1], color=colors[i], linewidth=1.0, alpha=0.8)
    ax.plot(traj.leader_q[:, 0], traj.leader_q[:, 1], label="leader path", **DESIRED_STYLE | {"color": "0.2", "linestyle": "-."})
    draw_scene(ax, scene, len(traj.t) - 1, [layer for layer in SCENE_LAYERS if layer.on_paths])
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    title = "Trajectories" + (f" (seed {scene.seed})" if scene.seed is not None else "")
    ax.set_title(title)
    _legend(ax)


def plot_final_formation(ax: Axes, scene: Scene, k: int = -1) -> None:
    """The formation at frame ``k`` (default: the last) with its α-edges, in a square view around the leader.

    Failed agents left behind outside that view are not shown.
    """
    k = k % len(scene.traj.t)
    draw_scene(ax, scene, k)
    cx, cy, half = view_limits(scene, k)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_title(f"Formation at t = {scene.traj.t[k]:.1f} s, N = {int(scene.traj.n_agents[k, 0])}")
    _legend(ax)
