"""Plan-view figures: the agents' paths over the whole run, and the final formation."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from .base import DESIRED_STYLE, agent_colors, failure_times
from .scene import SCENE_LAYERS, Scene, draw_scene, view_limits

__all__ = ["plot_trajectories", "plot_final_formation"]


def _legend(ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="best", fontsize="small", framealpha=0.8)


def _formations_before_failures(ax: Axes, scene: Scene) -> None:
    """Faint desired circles and agents at the frame just before each failure (Fig. 7a–e)."""
    traj = scene.traj
    colors = agent_colors(traj.q.shape[2])
    for n, (t_fail, _) in enumerate(failure_times(traj)):
        k = max(int(np.searchsorted(traj.t, t_fail - 1e-9)) - 1, 0)
        centre = traj.leader_q[k, :2]
        ax.add_patch(Circle(tuple(centre), float(traj.d_L[k, 0]), fill=False, color="0.6", linestyle=":", linewidth=1.0, label="formation before a failure" if n == 0 else None))
        alive = traj.alive[k, 0]
        ax.scatter(*traj.q[k, 0, alive, :2].T, c=colors[alive], s=14, alpha=0.6, zorder=3)


def plot_trajectories(ax: Axes, scene: Scene) -> None:
    """Each agent's path (until it fails), the leader's path, the desired circle and failed agents.

    Faint circles show the formation just before each failure.

    The scene layers with ``on_paths`` (circle, agents, failed agents, leader
    and any registered feature layers) are drawn at the final frame.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj = scene.traj
    q = traj.q[:, 0, :, :2]
    alive = traj.alive[:, 0]
    colors = agent_colors(q.shape[1])
    for i in range(q.shape[1]):
        path = np.where(alive[:, i, None], q[:, i], np.nan)
        ax.plot(path[:, 0], path[:, 1], color=colors[i], linewidth=1.0, alpha=0.8)
    ax.plot(traj.leader_q[:, 0], traj.leader_q[:, 1], label="leader path", **DESIRED_STYLE | {"color": "0.2", "linestyle": "-."})
    _formations_before_failures(ax, scene)
    draw_scene(ax, scene, len(traj.t) - 1, [layer for layer in SCENE_LAYERS if layer.on_paths])
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    title = "Trajectories" + (f" (seed {scene.seed})" if scene.seed is not None else "")
    ax.set_title(title)
    _legend(ax)


def plot_final_formation(ax: Axes, scene: Scene, k: int = -1) -> None:
    """The formation at frame ``k`` (default: the last) with its α-edges, in a square view around the leader.

    Failed agents left behind outside that view are not shown.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    k : int, optional
    """
    k = k % len(scene.traj.t)
    draw_scene(ax, scene, k)
    cx, cy, half = view_limits(scene, k)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_title(f"Formation at t = {scene.traj.t[k]:.1f} s, N = {int(scene.traj.n_agents[k, 0])}")
    _legend(ax)
