"""Figures of the obstacle scenarios; each draws on a given matplotlib Axes.

Every function takes ``(traj, cfg, ax)`` (a :class:`~flockform.trajectory.Trajectory`,
the :class:`~flockform.config.ScenarioConfig` it was run with, and an Axes) plus
keyword options, draws, and returns the Axes, so a figure pipeline can lay them
out. :func:`plot_layout` needs no trajectory. Matplotlib is imported by the
caller; this module only uses the Axes it is given.

Run ``python -m flockform.plots_obstacles OUT_DIR`` to write the layout and
outcome figures of the three built-in obstacle scenarios (seed 0).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .config import ScenarioConfig
from .obstacle_extension import SCALING_KINDS, formation_radius, obstacle_clearance
from .obstacles import ObstacleField
from .trajectory import Trajectory

__all__ = ["plot_layout", "plot_obstacle_trajectories", "plot_clearance", "plot_radius_events", "main"]

_EVENT_COLOURS = {"expand": "tab:green", "shrink": "tab:red", "restore": "tab:gray"}


def _draw_obstacles(cfg: ScenarioConfig, ax, t: float = 0.0, with_range: bool = True) -> None:
    from matplotlib.patches import Circle

    field = ObstacleField.from_config(cfg.obstacles)
    d_nominal = 2 * np.sin(np.pi / cfg.agents.n) * cfg.shape.d_L
    d_prime = cfg.obstacles.d_prime_ratio * d_nominal
    for k, (c, r) in enumerate(zip(field.centers(t), field.radii)):
        ax.add_patch(Circle(c[:2], r, color="0.35", alpha=0.8, zorder=2))
        if with_range:
            ax.add_patch(Circle(c[:2], r + d_prime, fill=False, ls=":", color="0.35", zorder=2))
        ax.annotate(f"circles[{k}]", c[:2], ha="center", va="center", color="w", fontsize=7, zorder=3)
    for w in cfg.obstacles.walls:
        y = w.reference().position(t)[:2]
        n = w.unit_normal[:2]
        tangent = np.array([-n[1], n[0]])
        pts = np.stack([y - 100 * tangent, y + 100 * tangent])
        ax.plot(pts[:, 0], pts[:, 1], color="0.35", lw=3, zorder=2)


def plot_layout(cfg: ScenarioConfig, ax, *, leader_times: int = 6):
    """Obstacles (with the nominal β range d′ dotted), leader path and the initial-position spread."""
    from matplotlib.patches import Circle

    from .runner import build_leader

    _draw_obstacles(cfg, ax)
    leader = build_leader(cfg.leader)
    ts = np.linspace(0.0, cfg.simulation.t_final, 200)
    path = np.array([leader.position(t) for t in ts])
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1, label="leader path")
    ax.add_patch(Circle((0.0, 0.0), 2 * cfg.agents.init_std, fill=False, color="tab:blue", ls="--", label=r"initial 2$\sigma$"))
    for t in np.linspace(0.0, cfg.simulation.t_final, leader_times):
        ax.add_patch(Circle(leader.position(t)[:2], cfg.shape.d_L, fill=False, color="tab:orange", alpha=0.4))
    ax.plot([], [], color="tab:orange", alpha=0.4, label=f"ring d_L = {cfg.shape.d_L:g}")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(cfg.name)
    ax.legend(loc="upper left", fontsize=7)
    return ax


def plot_obstacle_trajectories(traj: Trajectory, cfg: ScenarioConfig, ax, *, member: int = 0, snapshots: int = 5):
    """Agent paths through the obstacle field, with ring snapshots and the leader path."""
    q = traj.q[:, member]
    _draw_obstacles(cfg, ax, with_range=False)
    for i in range(q.shape[1]):
        ax.plot(q[:, i, 0], q[:, i, 1], lw=0.6, alpha=0.8)
    ax.plot(traj.leader_q[:, 0], traj.leader_q[:, 1], "k--", lw=1, label="leader")
    for j in np.linspace(0, len(traj.t) - 1, snapshots).astype(int):
        alive = traj.alive[j, member]
        ax.plot(q[j, alive, 0], q[j, alive, 1], "o", ms=3, color="k")
        ax.annotate(f"{traj.t[j]:.0f} s", traj.leader_q[j, :2], fontsize=7)
    ax.set_aspect("equal")
    ax.set_title(f"{cfg.name}: trajectories (member {member})")
    return ax


def plot_clearance(traj: Trajectory, cfg: ScenarioConfig, ax, *, member: int = 0):
    """Smallest agent clearance to each obstacle surface over time (below 0 = collision)."""
    clear = obstacle_clearance(cfg, traj)[:, member]
    names = ObstacleField.from_config(cfg.obstacles).names
    for k, name in enumerate(names):
        ax.plot(traj.t, np.nanmin(clear[:, :, k], axis=1), lw=1, label=name)
    d_prime = cfg.obstacles.d_prime_ratio * traj.spacing[:, member]
    ax.plot(traj.t, d_prime, "k:", lw=1, label="d′(t)")
    ax.axhline(0.0, color="r", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("min clearance")
    ax.set_ylim(min(-0.5, float(np.nanmin(clear)) - 0.2), 4 * float(np.nanmax(d_prime)))
    ax.legend(fontsize=7)
    return ax


def plot_radius_events(traj: Trajectory, cfg: ScenarioConfig, ax, *, member: int = 0):
    """Desired radius d_L(t), measured mean agent–leader distance, and scaling events."""
    ax.plot(traj.t, traj.d_L[:, member], "k-", lw=1.5, label="d_L(t) desired")
    ax.plot(traj.t, formation_radius(traj)[:, member], lw=1, label="mean ‖q_i − q_r‖")
    for e in traj.events:
        if e.get("batch") == member and e.get("kind") in SCALING_KINDS:
            ax.axvline(e["time_s"], color=_EVENT_COLOURS[e["kind"]], ls="--", lw=1)
            ax.annotate(e["kind"], (e["time_s"], e["d_L"]), rotation=90, fontsize=7, va="bottom")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("radius")
    ax.legend(fontsize=7)
    return ax


def main(argv: list[str] | None = None) -> int:
    """Write ``layouts.png`` and ``<scenario>.png`` (seed 0) for the obstacle scenarios into OUT_DIR."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .runner import run_scenario
    from .scenarios import get_config

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m flockform.plots_obstacles OUT_DIR", file=sys.stderr)
        return 2
    out = Path(args[0])
    out.mkdir(parents=True, exist_ok=True)
    names = ["obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling"]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 10))
    for ax, name in zip(axes, names):
        plot_layout(get_config(name), ax)
    _save(fig, out / "layouts.png")
    for name in names:
        res = run_scenario(name, seeds=[0])
        fig, axes = plt.subplots(3, 1, figsize=(9, 11))
        plot_obstacle_trajectories(res.trajectory, res.config, axes[0])
        plot_clearance(res.trajectory, res.config, axes[1])
        plot_radius_events(res.trajectory, res.config, axes[2])
        _save(fig, out / f"{name}.png")
    return 0


def _save(fig, path: Path) -> None:
    """Save atomically: write a temporary file in the same folder, then rename."""
    import os

    import matplotlib.pyplot as plt

    tmp = path.with_name(path.name + ".tmp.png")
    fig.tight_layout()
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


if __name__ == "__main__":
    sys.exit(main())
