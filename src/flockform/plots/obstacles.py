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

__all__ = ["draw_obstacles", "plot_clearance", "plot_radius_events", "plot_layout", "OBSTACLE_SCENARIOS"]

OBSTACLE_SCENARIOS: tuple[str, ...] = ("obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling")
_OBSTACLE_STYLE = {"color": "0.45", "alpha": 0.85, "zorder": 1}
_EVENT_COLOURS = {"expand": "tab:green", "shrink": "tab:red", "restore": "0.4"}


def _has_obstacles(cfg: ScenarioConfig | None) -> bool:
    return cfg is not None and cfg.obstacles is not None


def _draw_field(ax: Axes, cfg: ScenarioConfig, t: float, d_prime: float | None = None) -> None:
    """Obstacles at time t; with ``d_prime`` also their β range as dotted circles."""
    field = ObstacleField.from_config(cfg.obstacles)
    for k, (c, r) in enumerate(zip(field.centers(t), field.radii)):
        ax.add_patch(Circle(tuple(c[:2]), float(r), label="obstacles" if k == 0 else None, **_OBSTACLE_STYLE))
        if d_prime is not None:
            ax.add_patch(Circle(tuple(c[:2]), float(r + d_prime), fill=False, linestyle=":", color="0.35", label="β range d′" if k == 0 else None))
    for _, items in field.extra:
        for item in items:
            item.draw(ax, t)
    for w in cfg.obstacles.walls:
        y = w.reference().position(t)[:2]
        n = w.unit_normal[:2]
        tangent = np.array([-n[1], n[0]]) * 1e3
        ax.axline(tuple(y), tuple(y + tangent), color="0.35", linewidth=3, zorder=1)


def draw_obstacles(ax: Axes, scene: Scene, k: int) -> None:
    """Scene layer: the obstacles at frame ``k`` (nothing for runs without obstacles).

    Parameters
    ----------
    ax : Axes
    scene : Scene
    k : int
    """
    if _has_obstacles(scene.config):
        _draw_field(ax, scene.config, float(scene.traj.t[k]))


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
    # d′ as the β term uses it: d(t), or the d of the first frame with spacing = "nominal" (DESIGN §3)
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
    _draw_field(ax, cfg, 0.0, d_prime)
    leader = build_leader(cfg.leader)
    times = np.linspace(0.0, cfg.simulation.t_final, 200)
    path = np.array([leader.position(t) for t in times])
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
