"""Figures of 3-D runs: the paths in 3-D and their three projections.

``trajectories_3d`` (registered for runs with ``agents.dim = 3``) draws, on one
figure, a 3-D view of every agent's path, the leader's path, the final desired
circle (in the ``[formation]`` plane, or the x–y plane) and the spheres, plus
the x–y, x–z and y–z projections of the same. The plan-view figures of every
run stay x–y projections. :func:`draw_frame_3d` draws one frame of the same
layout for the animation of a 3-D run (:func:`flockform.animation.render_frames`):
agents, α-edges, leader, desired circle, spheres and walls at that frame, in a
3-D view and the three projections.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle

from ..scenario.config import ScenarioConfig
from .base import DESIRED_STYLE, FAILED_STYLE, LEADER_STYLE, agent_colors
from .registry import register_figure
from .scene import Scene, alpha_edges

__all__ = ["plot_trajectories_3d", "circle_points", "plane_in_cube", "formation_normal", "draw_frame_3d", "PROJECTIONS"]

#: The three projections of 3-D figures and animation frames: (first axis, second axis, their names).
PROJECTIONS: tuple[tuple[int, int, str, str], ...] = ((0, 1, "x", "y"), (0, 2, "x", "z"), (1, 2, "y", "z"))

_PROJECTIONS = PROJECTIONS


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


def formation_normal(cfg: ScenarioConfig | None) -> np.ndarray:
    """Unit normal of the desired circle's plane: the ``[formation]`` plane's, else z.

    Parameters
    ----------
    cfg : ScenarioConfig or None

    Returns
    -------
    ndarray, shape (3,)
    """
    if cfg is not None and cfg.formation is not None:
        return np.array(cfg.formation.unit_normal, dtype=float)
    return np.array([0.0, 0.0, 1.0])


def plane_in_cube(point: np.ndarray, normal: np.ndarray, centre: np.ndarray, half: float) -> np.ndarray | None:
    """The polygon where the plane through ``point`` with ``normal`` cuts the cube around ``centre``.

    Parameters
    ----------
    point, normal : ndarray, shape (3,)
        A point of the plane and its normal (any non-zero length).
    centre : ndarray, shape (3,)
        Centre of the axis-aligned cube.
    half : float
        Its half side, > 0.

    Returns
    -------
    ndarray, shape (M, 3), 3 <= M <= 6, or None
        The polygon's corners in order around it, or None when the plane misses the cube.
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    corners = centre + half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    side = (corners - point) @ n  # signed distance of each corner to the plane
    points = []
    for a in range(8):
        for b in range(a + 1, 8):
            if bin(a ^ b).count("1") != 1:  # the 12 edges join corners that differ in one coordinate
                continue
            if side[a] == 0.0:
                points.append(corners[a])
            elif side[a] * side[b] < 0:
                s = side[a] / (side[a] - side[b])
                points.append(corners[a] + s * (corners[b] - corners[a]))
    if len(points) < 3:
        return None
    pts = np.unique(np.round(np.array(points), 12), axis=0)
    if len(pts) < 3:
        return None
    mid = pts.mean(axis=0)
    e1 = pts[0] - mid
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    order = np.argsort(np.arctan2((pts - mid) @ e2, (pts - mid) @ e1))
    return pts[order]


def draw_frame_3d(ax3, projections: list[Axes], scene: Scene, k: int, centre: np.ndarray, half: float) -> None:
    """Frame ``k`` of a 3-D run: a 3-D view on ``ax3`` and the x–y, x–z, y–z projections.

    Every panel shows the cube of side ``2 half`` around ``centre``: agents
    (failed ones as crosses), α-edges, the leader, the desired circle of radius
    d_L in the formation plane (:func:`formation_normal`), the spheres and the
    walls at time ``t[k]`` (in 3-D their cut through the cube, in a projection
    the walls seen edge-on).

    Parameters
    ----------
    ax3 : Axes3D
        A ``projection="3d"`` axes.
    projections : list of Axes, length 3
        Axes of the x–y, x–z and y–z projections.
    scene : Scene
        A 3-D run, trajectory of shape (T, 1, N, 3).
    k : int
        Recorded frame.
    centre : ndarray, shape (3,)
    half : float
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from ..obstacles import ObstacleField
    from .obstacles import clip_line_to_box

    traj, cfg = scene.traj, scene.config
    t = float(traj.t[k])
    q, alive = traj.q[k, 0], traj.alive[k, 0]
    colors = agent_colors(q.shape[0])
    lead = traj.leader_q[k]
    ring = circle_points(lead, float(traj.d_L[k, 0]), formation_normal(cfg))
    edges = alpha_edges(scene, k)
    spheres: list[tuple[np.ndarray, float]] = []
    walls: list[tuple[np.ndarray, np.ndarray]] = []
    if cfg is not None and cfg.obstacles is not None:
        field = ObstacleField.from_config(cfg.obstacles)
        spheres = [(c, float(r)) for c, r in zip(field.centers(t), field.radii) if np.all(np.abs(c - centre) <= half + r)]
        walls = [(w.reference().position(t), w.unit_normal) for w in cfg.obstacles.walls]
    lo, hi = centre - half, centre + half

    ax3.scatter(*q[alive].T, c=colors[alive], s=30, edgecolors="black", linewidths=0.5, depthshade=False)
    if (~alive).any():
        ax3.scatter(*q[~alive].T, **FAILED_STYLE)
    if edges.size:
        ax3.add_collection3d(Line3DCollection(q[edges], colors="tab:blue", linewidths=0.8, alpha=0.6))
    ax3.scatter(*lead, **LEADER_STYLE)
    ax3.plot(*ring.T, **DESIRED_STYLE)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    for c, r in spheres:
        ax3.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v),
                         color="0.5", alpha=0.5, linewidth=0, axlim_clip=True)
    for y, n in walls:
        poly = plane_in_cube(y, n, centre, half)
        if poly is not None:
            ax3.add_collection3d(Poly3DCollection([poly], facecolors="0.6", alpha=0.3, edgecolors="0.35"))
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect((1.0, 1.0, 1.0))
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlabel("z")
    for axp, (a, b, la, lb) in zip(projections, PROJECTIONS):
        axp.scatter(q[alive, a], q[alive, b], c=colors[alive], s=18, edgecolors="black", linewidths=0.4, zorder=4)
        if (~alive).any():
            axp.scatter(q[~alive, a], q[~alive, b], **FAILED_STYLE)
        if edges.size:
            axp.add_collection(LineCollection(q[edges][:, :, [a, b]], colors="tab:blue", linewidths=0.8, alpha=0.6, zorder=2))
        axp.scatter([lead[a]], [lead[b]], **LEADER_STYLE)
        axp.plot(ring[:, a], ring[:, b], **DESIRED_STYLE)
        for c, r in spheres:
            axp.add_patch(Circle((c[a], c[b]), r, color="0.5", alpha=0.7))
        for y, n in walls:
            if abs(n[3 - a - b]) > 1e-9:  # not edge-on in this projection
                continue
            seg = clip_line_to_box(np.array([y[a], y[b]]), np.array([-n[b], n[a]]), lo[[a, b]], hi[[a, b]])
            if seg is not None:
                axp.plot(seg[:, 0], seg[:, 1], color="0.35", linewidth=3, solid_capstyle="butt", zorder=1)
        axp.set_xlim(lo[a], hi[a])
        axp.set_ylim(lo[b], hi[b])
        axp.set_aspect("equal")
        axp.set_xlabel(la)
        axp.set_ylabel(lb)
        axp.set_title(f"{la}–{lb}", fontsize=9)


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
