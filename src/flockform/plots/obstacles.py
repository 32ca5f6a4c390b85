"""Figures of runs with obstacles and size scaling.

* an ``obstacles`` scene layer: the obstacles at frame k (moving ones where
  they are then), so the trajectories figure, the final-formation figure and
  every animation frame show them;
* ``obstacle_clearance``: the smallest agent clearance to each obstacle over
  time, with d′(t);
* ``radius_events``: desired d_L(t), the measured radius and the scaling events;
* :func:`plot_layout`: a scenario's layout from its config alone (docs figure).

``python scripts/obstacle_figures.py OUT_DIR`` writes the layout figure and, for
seed 0 of each obstacle scenario, all registered figures.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from ..terms.beta import BetaSettings
from ..scenario.config import ScenarioConfig
from ..geometry import polygon_spacing
from ..metrics.obstacles import SCALING_KINDS, formation_radius, obstacle_clearance
from ..obstacles import ObstacleField
from .base import DESIRED_STYLE
from .registry import register_figure
from .scene import Layer, Scene, register_layer

__all__ = ["draw_obstacles", "plot_clearance", "plot_radius_events", "plot_layout", "clip_line_to_box", "scene_box", "OBSTACLE_SCENARIOS"]

OBSTACLE_SCENARIOS: tuple[str, ...] = ("obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling", "obstacles-corridor")
_OBSTACLE_STYLE = {"color": "0.45", "alpha": 0.85, "zorder": 1}
_EVENT_COLOURS = {"expand": "tab:green", "shrink": "tab:red", "restore": "0.4"}


def _has_obstacles(cfg: ScenarioConfig | None) -> bool:
    return cfg is not None and cfg.obstacles is not None


def clip_line_to_box(point: np.ndarray, direction: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """The segment of the line ``point + s · direction`` inside the box ``[lo, hi]`` (Liang–Barsky).

    Parameters
    ----------
    point, direction : ndarray, shape (2,)
    lo, hi : ndarray, shape (2,)
        Corners of the box, ``lo < hi``.

    Returns
    -------
    ndarray, shape (2, 2), or None
        The two end points (rows), or ``None`` when the line misses the box.
    """
    s_lo, s_hi = -np.inf, np.inf
    for axis in range(2):
        if abs(direction[axis]) < 1e-15:
            if not lo[axis] <= point[axis] <= hi[axis]:
                return None
            continue
        a = (lo[axis] - point[axis]) / direction[axis]
        b = (hi[axis] - point[axis]) / direction[axis]
        s_lo, s_hi = max(s_lo, min(a, b)), min(s_hi, max(a, b))
    if s_lo > s_hi:
        return None
    return np.array([point + s_lo * direction, point + s_hi * direction])


def scene_box(scene: Scene, pad: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """The x–y box of everything a plan view of ``scene`` shows: agents (all frames), leader, circles, nearby walls.

    Padded by ``pad`` of its span (at least 1 length unit). A wall whose trace passes
    within one span of the box centre grows the box to its foot point (the point of the
    wall nearest the centre), so that it shows; walls are then clipped to the box and
    never stretch the axes.

    Parameters
    ----------
    scene : Scene
        The run shown (config and trajectory).
    pad : float
        Margin as a fraction of the box's span on each side (default 0.05).
    """
    traj, cfg = scene.traj, scene.config
    pts = [traj.q[:, 0, :, :2].reshape(-1, 2), traj.leader_q[:, :2]]
    lo, hi = np.min([p.min(axis=0) for p in pts], axis=0), np.max([p.max(axis=0) for p in pts], axis=0)
    if _has_obstacles(cfg) and cfg.obstacles.circles:
        field = ObstacleField.from_config(cfg.obstacles)
        for t in (float(traj.t[0]), float(traj.t[-1])):
            c = field.centers(t)[:, :2]
            lo = np.minimum(lo, (c - field.radii[:, None]).min(axis=0))
            hi = np.maximum(hi, (c + field.radii[:, None]).max(axis=0))
    if _has_obstacles(cfg):
        centre, span = (lo + hi) / 2, float(np.max(hi - lo))
        for w in cfg.obstacles.walls:
            n = w.unit_normal[:2]
            if np.hypot(*n) < 1e-9:
                continue
            n = n / np.hypot(*n)
            for t in (float(traj.t[0]), float(traj.t[-1])):
                y = w.reference().position(t)[:2]
                offset = float(np.dot(centre - y, n))
                if abs(offset) <= span:
                    foot = centre - offset * n
                    lo, hi = np.minimum(lo, foot), np.maximum(hi, foot)
    margin = np.maximum(pad * (hi - lo), 1.0)
    return lo - margin, hi + margin


def _draw_field(ax: Axes, cfg: ScenarioConfig, t: float, d_prime: float | None = None, box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Obstacles at time t; with ``d_prime`` also their β range as dotted circles.

    Walls are drawn as the segment of their x–y trace inside ``box`` (see :func:`scene_box`);
    without a box, inside the current axes limits.
    """
    field = ObstacleField.from_config(cfg.obstacles)
    for k, (c, r) in enumerate(zip(field.centers(t), field.radii)):
        ax.add_patch(Circle(tuple(c[:2]), float(r), label="obstacles" if k == 0 else None, **_OBSTACLE_STYLE))
        if d_prime is not None:
            ax.add_patch(Circle(tuple(c[:2]), float(r + d_prime), fill=False, linestyle=":", color="0.35", label="β range d′" if k == 0 else None))
    for _, items in field.extra:
        for item in items:
            item.draw(ax, t)
    if box is None:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        box = (np.array([x0, y0]), np.array([x1, y1]))
    for j, w in enumerate(cfg.obstacles.walls):
        n = w.unit_normal[:2]
        if np.hypot(*n) < 1e-9:  # a floor or ceiling (normal along z) has no trace in the x–y plane
            continue
        y = w.reference().position(t)[:2]
        seg = clip_line_to_box(y, np.array([-n[1], n[0]]), *box)
        if seg is not None:
            ax.plot(seg[:, 0], seg[:, 1], color="0.35", linewidth=3, zorder=1, solid_capstyle="butt", label="walls" if j == 0 else None)


def draw_obstacles(ax: Axes, scene: Scene, k: int) -> None:
    """Scene layer: the obstacles at frame ``k`` (nothing for runs without obstacles).

    Parameters
    ----------
    ax : Axes
    scene : Scene
    k : int
    """
    if _has_obstacles(scene.config):
        _draw_field(ax, scene.config, float(scene.traj.t[k]), box=scene_box(scene))


def plot_clearance(ax: Axes, scene: Scene) -> None:
    """Smallest clearance of an alive agent to each obstacle surface over time; below 0 is a collision.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj, cfg = scene.traj, scene.config
    clear = obstacle_clearance(cfg, traj)[:, 0]
    for k, name in enumerate(ObstacleField.from_config(cfg.obstacles).names):
        ax.plot(traj.t, np.nanmin(clear[:, :, k], axis=1), linewidth=1.0, label=name)
    # d′ as the β term uses it: d(t), or the d of the first frame with spacing = "nominal" (reading 3, docs/readings.md)
    beta = BetaSettings.from_config(cfg.obstacles, traj.spacing[0])
    d_prime = np.broadcast_to(beta.ranges(traj.spacing)[0], traj.spacing.shape)[:, 0]
    ax.step(traj.t, d_prime, where="post", label="d′(t)", **DESIRED_STYLE)
    ax.axhline(0.0, color="tab:red", linewidth=1.0, label="surface")
    low = min(-0.5, float(np.nanmin(clear)) - 0.2)
    ax.set_ylim(low, 4.0 * float(np.nanmax(d_prime)))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("min clearance")
    ax.set_title("Clearance to the obstacles")
    ax.legend(fontsize="x-small", loc="upper right")


def plot_radius_events(ax: Axes, scene: Scene) -> None:
    """Desired d_L(t), the measured mean agent–leader distance, and the size-scaling events.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    """
    traj = scene.traj
    ax.plot(traj.t, formation_radius(traj)[:, 0], color="tab:blue", linewidth=1.0, label="mean ‖q_i − q_r‖")
    ax.step(traj.t, traj.d_L[:, 0], where="post", label="desired $d_L$", **DESIRED_STYLE)
    seen = set()
    for e in traj.events:
        if e.get("kind") in SCALING_KINDS:
            kind = e["kind"]
            ax.axvline(e["time_s"], color=_EVENT_COLOURS[kind], linestyle=":", linewidth=1.2, label=kind if kind not in seen else None)
            seen.add(kind)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("radius")
    ax.set_title("Formation radius and scaling events")
    ax.legend(fontsize="x-small", loc="upper right")


def plot_layout(ax: Axes, cfg: ScenarioConfig, rings: int = 6) -> None:
    """A scenario's layout from its config: obstacles with their nominal β range, leader path, start spread.

    Parameters
    ----------
    ax : Axes
    cfg : ScenarioConfig
    rings : int, optional
    """
    from ..scenario.runner import build_leader

    d_prime = cfg.obstacles.d_prime_at(polygon_spacing(cfg.agents.n, cfg.shape.d_L))
    leader = build_leader(cfg.leader, cfg.agents.dim)
    times = np.linspace(0.0, cfg.simulation.t_final, 200)
    path = np.array([leader.position(t) for t in times])
    reach = 2 * cfg.agents.init_std + cfg.shape.d_L
    lo = np.minimum(path[:, :2].min(axis=0) - cfg.shape.d_L, -reach)
    hi = np.maximum(path[:, :2].max(axis=0) + cfg.shape.d_L, reach)
    for c in cfg.obstacles.circles:
        if c.center is not None:
            lo, hi = np.minimum(lo, np.array(c.center[:2]) - c.radius), np.maximum(hi, np.array(c.center[:2]) + c.radius)
    _draw_field(ax, cfg, 0.0, d_prime, box=(lo - 1.0, hi + 1.0))
    ax.plot(path[:, 0], path[:, 1], label="leader path", **DESIRED_STYLE | {"color": "0.2", "linestyle": "-."})
    ax.add_patch(Circle((0.0, 0.0), 2 * cfg.agents.init_std, fill=False, color="tab:blue", linestyle="--", label="start, 2σ"))
    for j, t in enumerate(np.linspace(0.0, cfg.simulation.t_final, rings)):
        ax.add_patch(Circle(tuple(leader.position(t)[:2]), cfg.shape.d_L, fill=False, color="tab:orange", alpha=0.5, label="ring $d_L$" if j == 0 else None))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_title(cfg.name)
    ax.legend(fontsize="x-small", loc="upper left")


register_layer(Layer("obstacles", draw_obstacles), before="desired-circle")
register_figure("obstacle_clearance", plot_clearance, applies=_has_obstacles)
register_figure("radius_events", plot_radius_events, applies=_has_obstacles)
