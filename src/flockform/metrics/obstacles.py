"""Metrics of runs with obstacles and size scaling (Secs. II-C, II-D).

Clearance of every agent to every obstacle surface, the measured formation
radius, the smallest inter-agent distance once the polygon is formed, and the
scaling events recorded by :class:`~flockform.supervisors.scaling.ScalingSupervisor`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..obstacles import ObstacleField
from ..trajectory import Trajectory
from .formation import closest_pair_per_frame, leader_distances, time_to_form

if TYPE_CHECKING:
    from ..scenario.config import ScenarioConfig

__all__ = ["SCALING_KINDS", "obstacle_clearance", "formation_radius", "min_distance_after_forming", "scaling_events"]

SCALING_KINDS: tuple[str, ...] = ("expand", "shrink", "restore")


def obstacle_clearance(cfg: ScenarioConfig, traj: Trajectory) -> np.ndarray:
    """Signed clearance of every agent to every obstacle per frame, NaN for failed agents.

    Parameters
    ----------
    cfg : ScenarioConfig
        Has an ``[obstacles]`` table with K obstacles.
    traj : Trajectory
        Shapes (T, B, N, D).

    Returns
    -------
    ndarray, shape (T, B, N, K)
    """
    field = ObstacleField.from_config(cfg.obstacles)
    clear = field.clearance_history(traj.q, traj.t)
    return np.where(traj.alive[..., None], clear, np.nan)


def formation_radius(traj: Trajectory) -> np.ndarray:
    """Measured formation radius: mean distance of the alive agents to the leader, shape (T, B).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).

    Returns
    -------
    ndarray, shape (T, B)
    """
    q_r = np.broadcast_to(traj.leader_q[:, None, :], traj.q.shape[:2] + (traj.q.shape[-1],))
    return np.nanmean(leader_distances(traj.q, q_r, traj.alive), axis=-1)


def min_distance_after_forming(traj: Trajectory) -> list[float | None]:
    """Smallest inter-agent distance from the first formed frame on, per member (None if never formed).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).

    Returns
    -------
    list of float or None
        Length B.
    """
    formed_at = time_to_form(traj)
    dist = closest_pair_per_frame(traj.q, traj.alive)  # (T, B)
    return [None if np.isnan(t0) else float(dist[traj.t >= t0 - 1e-9, b].min()) for b, t0 in enumerate(formed_at)]


def scaling_events(traj: Trajectory, member: int) -> list[dict]:
    """Scaling events of batch member ``member``: ``[{time_s, kind, d_L}]`` in time order.

    Parameters
    ----------
    traj : Trajectory
    member : int
        Batch member index.

    Returns
    -------
    list of dict
    """
    return [
        {"time_s": float(e["time_s"]), "kind": e["kind"], "d_L": float(e["d_L"])}
        for e in traj.events
        if e.get("batch") == member and e.get("kind") in SCALING_KINDS
    ]
