"""Figures of 3-D runs: the paths in 3-D and their three projections.

``trajectories_3d`` (registered for runs with ``agents.dim = 3``) draws, on one
figure, a 3-D view of every agent's path, the leader's path, the final desired
circle (in the ``[formation]`` plane, or the x–y plane) and the spheres, plus
the x–y, x–z and y–z projections of the same. The plan-view figures of every
run stay x–y projections.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from ..scenario.config import ScenarioConfig
from .base import DESIRED_STYLE, agent_colors
from .registry import register_figure
from .scene import Scene

__all__ = ["plot_trajectories_3d", "circle_points"]

_PROJECTIONS = ((0, 1, "x", "y"), (0, 2, "x", "z"), (1, 2, "y", "z"))


def _is_3d(cfg: ScenarioConfig | None) -> bool:
    return cfg is not None and cfg.agents.dim == 3


def circle_points(centre: np.ndarray, radius: float, normal: np.ndarray, n: int = 97) -> np.ndarray:
    """``n`` points of the circle of ``radius`` around ``centre`` in the plane with ``normal``, shape (n, 3).

    Parameters
    ----------
    centre : ndarray, shape (3,)
        Centre of the circle.
    radius : float
        Its radius, >= 0.
    normal : ndarray, shape (3,)
        Normal of its plane (any non-zero length).
    n : int
        Number of points (default 97; the first equals the last).
    """
    from ..scenario.features.formation import plane_rotation

    R = plane_rotation(normal)  # rows e1, e2, n
    a = np.linspace(0.0, 2 * np.pi, n)
    return centre + radius * (np.cos(a)[:, None] * R[0] + np.sin(a)[:, None] * R[1])


def _spheres(cfg: ScenarioConfig | None) -> list[tuple[np.ndarray, float]]:
    if cfg is None or cfg.obstacles is None:
        return []
    return [(np.array(c.center, dtype=float), float(c.radius)) for c in cfg.obstacles.circles if c.center is not None]


def _walls(ax: Axes, cfg: ScenarioConfig | None, a: int, b: int) -> None:
    """Walls seen edge-on in the (a, b) projection (normal with no part along the third axis), clipped to the data."""
    from .obstacles import clip_line_to_box

    if cfg is None or cfg.obstacles is None:
        return
    c = 3 - a - b
    lim = ax.dataLim
    margin = 0.05 * max(lim.width, lim.height, 1.0)
    lo, hi = np.array([lim.x0 - margin, lim.y0 - margin]), np.array([lim.x1 + margin, lim.y1 + margin])
    for k, w in enumerate(cfg.obstacles.walls):
        n = w.unit_normal
        if w.point is None or abs(n[c]) > 1e-9:
            continue
        y = np.array(w.point, dtype=float)
        lo, hi = np.minimum(lo, [y[a], y[b]]), np.maximum(hi, [y[a], y[b]])
        seg = clip_line_to_box(np.array([y[a], y[b]]), np.array([-n[b], n[a]]), lo, hi)
        if seg is not None:
            ax.plot(seg[:, 0], seg[:, 1], color="0.35", linewidth=3, solid_capstyle="butt", label="wall" if k == 0 else None)


def plot_trajectories_3d(ax: Axes, scene: Scene) -> None:
    """3-D paths (top left) and the x–y, x–z, y–z projections; replaces ``ax`` by a 2 × 2 grid.

    Parameters
    ----------
    ax : Axes
        The axes to replace; its figure receives the 2 × 2 grid.
    scene : Scene
        A 3-D run (``agents.dim = 3``), trajectory of shape (T, B, N, 3).
    """
    fig = ax.figure
    fig.delaxes(ax)
    traj, cfg = scene.traj, scene.config
    q, alive, lead = traj.q[:, 0], traj.alive[:, 0], traj.leader_q
    colors = agent_colors(q.shape[1])
    normal = np.array(cfg.formation.unit_normal) if cfg is not None and cfg.formation is not None else np.array([0.0, 0.0, 1.0])
    ring = circle_points(lead[-1], float(traj.d_L[-1, 0]), normal)
    spheres = _spheres(cfg)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    for i in range(q.shape[1]):
        path = q[alive[:, i], i]
        ax3.plot(*path.T, color=colors[i], linewidth=0.8)
        ax3.scatter(*path[-1], color=colors[i], s=12)
    ax3.plot(*lead.T, color="0.2", linestyle="-.", linewidth=1.0, label="leader path")
    ax3.plot(*ring.T, label="desired circle (end)", **DESIRED_STYLE)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    for c, r in spheres:
        ax3.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v), color="0.5", alpha=0.5, linewidth=0)
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlabel("z")
    ax3.set_title("3-D paths" + (f" (seed {scene.seed})" if scene.seed is not None else ""), fontsize=10)
    ax3.legend(fontsize="x-small", loc="upper left")
    for k, (a, b, la, lb) in enumerate(_PROJECTIONS, start=2):
        axp = fig.add_subplot(2, 2, k)
        for i in range(q.shape[1]):
            path = q[alive[:, i], i]
            axp.plot(path[:, a], path[:, b], color=colors[i], linewidth=0.7)
            axp.scatter(path[-1, a], path[-1, b], color=colors[i], s=10, zorder=3)
        axp.plot(lead[:, a], lead[:, b], color="0.2", linestyle="-.", linewidth=1.0)
        axp.plot(ring[:, a], ring[:, b], **DESIRED_STYLE)
        for c, r in spheres:
            axp.add_patch(Circle((c[a], c[b]), r, color="0.5", alpha=0.7))
        _walls(axp, cfg, a, b)
        axp.set_aspect("equal", adjustable="datalim")
        axp.set_xlabel(la)
        axp.set_ylabel(lb)
        axp.set_title(f"{la}–{lb} projection", fontsize=10)


register_figure("trajectories_3d", plot_trajectories_3d, size=(10.0, 8.5), applies=_is_3d)
