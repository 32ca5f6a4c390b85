"""Formation metrics of a multi-circle formation (Sec. III-D, Fig. 11).

Readings (docs/multicircle.md):

* **Ring membership.** At every frame each alive agent belongs to the planned
  ring whose radius is nearest to its leader distance.
* **Adjacent distances.** Per ring, agents are sorted by their angle around the
  leader and each is paired with the next on the same ring, cyclically (the
  single-circle ``angular`` rule of :mod:`flockform.metrics` applied to each
  ring). A ring with one member has no adjacent distance (NaN).
* **Complete.** A ring is complete when it holds exactly its planned count.
* **Formed.** Every ring is complete, every alive agent is within
  ``radius_tol · d`` of its ring's radius, and every adjacent distance is within
  ``spacing_tol · d`` of its ring's planned spacing ``2 sin(π/N_i) d_Li`` (= d
  for rings planned from counts).
* **Settled.** Formed, and every alive agent's speed relative to the leader
  is at most ``speed_tol · d`` per second, at every frame from a time t_s to the end, with
  at least ``hold_s`` between t_s and the end.
"""

from __future__ import annotations

import numpy as np

from ..rings import RingPlan
from ..trajectory import Trajectory
from ..errors import InputError

__all__ = ["assign_rings", "ring_counts", "ring_adjacent_distances", "RingFrames", "ring_frames", "relative_speed", "held_from", "ring_metrics"]


def assign_rings(dist: np.ndarray, alive: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Index of the ring whose radius is nearest to each agent's leader distance.

    Parameters
    ----------
    dist : ndarray, shape (..., N)
        Leader distances.
    alive : ndarray of bool, shape (..., N)
    radii : ndarray, shape (n,)

    Returns
    -------
    ndarray of int, shape (..., N)
        0 … n−1 for alive agents, n for failed ones.
    """
    nearest = np.argmin(np.abs(np.asarray(dist)[..., None] - np.asarray(radii, dtype=float)), axis=-1)
    return np.where(alive, nearest, len(radii))


def ring_counts(ring: np.ndarray, n_rings: int) -> np.ndarray:
    """Agents on each ring, shape ``ring.shape[:-1] + (n_rings,)``.

    Parameters
    ----------
    ring : np.ndarray
    n_rings : int
    """
    return np.stack([(ring == i).sum(axis=-1) for i in range(n_rings)], axis=-1)


def ring_adjacent_distances(q: np.ndarray, q_r: np.ndarray, ring: np.ndarray, n_rings: int) -> np.ndarray:
    """Distance from each agent to its angular successor on its own ring.

    Parameters
    ----------
    q : ndarray, shape (..., N, 2)
    q_r : ndarray, shape (..., 2)
        Leader position.
    ring : ndarray of int, shape (..., N)
        From :func:`assign_rings` (n = failed agent).
    n_rings : int

    Returns
    -------
    ndarray, shape (..., N)
        In agent order; NaN for failed agents and lone ring members.
    """
    rel = q - q_r[..., None, :]
    angle = np.mod(np.arctan2(rel[..., 1], rel[..., 0]), 2.0 * np.pi)
    key = ring * 8.0 + angle  # sorts by ring, then by angle (2π < 8)
    order = np.argsort(key, axis=-1)
    ring_s = np.take_along_axis(ring, order, axis=-1)
    counts = ring_counts(ring, n_rings + 1)
    starts = np.cumsum(counts, axis=-1) - counts  # first sorted index of each ring
    first = np.take_along_axis(starts, ring_s, axis=-1)
    last = first + np.take_along_axis(counts, ring_s, axis=-1) - 1
    idx = np.arange(q.shape[-2])
    nxt = np.where(idx < last, idx + 1, first)
    q_s = np.take_along_axis(q, order[..., None], axis=-2)
    gap_s = np.linalg.norm(np.take_along_axis(q_s, nxt[..., None], axis=-2) - q_s, axis=-1)
    gap_s = np.where((ring_s < n_rings) & (last > first), gap_s, np.nan)
    out = np.empty_like(gap_s)
    np.put_along_axis(out, order, gap_s, axis=-1)
    return out


class RingFrames:
    """Per-frame ring quantities of a trajectory (all frames, all members).

    Attributes
    ----------
    dist : ndarray, shape (T, B, N)
        Leader distances (NaN for failed agents).
    ring : ndarray of int, shape (T, B, N)
        Nearest planned ring (n for failed agents).
    counts : ndarray of int, shape (T, B, n)
    adjacent : ndarray, shape (T, B, N)
        Per-ring angular adjacent distances.
    radius_error : ndarray, shape (T, B, N)
        ``leader distance − radius of the agent's ring`` (NaN for failed agents).
    spacing_error : ndarray, shape (T, B, N)
        ``adjacent distance − planned spacing of the agent's ring``.
    """

    def __init__(self, traj: Trajectory, plan: RingPlan) -> None:
        if traj.q.shape[-1] != 2:
            raise InputError(f"ring metrics need planar trajectories (D = 2); got D = {traj.q.shape[-1]}")
        q_r = np.broadcast_to(traj.leader_q[:, None, :], traj.q.shape[:2] + (2,))
        rel = traj.q - q_r[..., None, :]
        self.dist = np.where(traj.alive, np.linalg.norm(rel, axis=-1), np.nan)
        self.ring = assign_rings(np.nan_to_num(self.dist), traj.alive, plan.radii)
        n = plan.n_rings
        self.counts = ring_counts(self.ring, n)
        self.adjacent = ring_adjacent_distances(traj.q, q_r, self.ring, n)
        radius = np.append(plan.radii, np.nan)[self.ring]
        spacing = np.append(plan.ring_spacing, np.nan)[self.ring]
        self.radius_error = self.dist - radius
        self.spacing_error = self.adjacent - spacing

    def complete(self, plan: RingPlan) -> np.ndarray:
        """Every ring holds exactly its planned count, shape (T, B)."""
        return np.all(self.counts == plan.counts, axis=-1)

    def formed(self, plan: RingPlan, radius_tol: float, spacing_tol: float) -> np.ndarray:
        """Complete, every agent within ``radius_tol·d`` of its ring, every gap within ``spacing_tol·d``; shape (T, B)."""
        d = plan.spacing
        on_ring = np.all(np.isnan(self.radius_error) | (np.abs(self.radius_error) <= radius_tol * d), axis=-1)
        spaced = np.all(np.isnan(self.spacing_error) | (np.abs(self.spacing_error) <= spacing_tol * d), axis=-1)
        return self.complete(plan) & on_ring & spaced


    def settled_mask(self, plan: RingPlan, radius_tol: float, spacing_tol: float, speed: np.ndarray, speed_tol: float) -> np.ndarray:
        """:meth:`formed` and every alive agent's speed relative to the leader at most ``speed_tol`` (m/s); shape (T, B).

        Parameters
        ----------
        speed : ndarray, shape (T, B, N)
            ``‖p_i − p_r‖`` (NaN for failed agents).
        """
        slow = np.all(np.isnan(speed) | (speed <= speed_tol), axis=-1)
        return self.formed(plan, radius_tol, spacing_tol) & slow


def relative_speed(traj: Trajectory) -> np.ndarray:
    """Speed of every alive agent relative to the leader, ``‖p_i − p_r‖``, shape (T, B, N) (NaN for failed agents).

    ``p_r`` is the trajectory's ``leader_p_tracked`` (as in
    :func:`flockform.metrics.formation.relative_speed_max`).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    """
    rel = traj.p - traj.leader_p_tracked[:, None, None, :]
    return np.where(traj.alive, np.linalg.norm(rel, axis=-1), np.nan)


def held_from(t: np.ndarray, mask: np.ndarray, window_s: float) -> list[float | None]:
    """Per member, the first time from which ``mask`` holds at every later frame, if that lasts ``window_s``.

    Parameters
    ----------
    t : ndarray, shape (T,)
    mask : ndarray of bool, shape (T, B)
    window_s : float
        The hold window: the mask must hold over ``[t_s, t_end]`` with
        ``t_end − t_s >= window_s``.

    Returns
    -------
    list of float or None
        ``t_s``, or None when the mask does not hold to the end for a window.
    """
    out = []
    for b, ts in enumerate(_settled_time(t, mask)):
        out.append(ts if ts is not None and t[-1] - ts >= window_s - 1e-9 else None)
    return out


def ring_frames(traj: Trajectory, plan: RingPlan) -> RingFrames:
    """:class:`RingFrames` of ``traj`` against ``plan``.

    Parameters
    ----------
    traj : Trajectory
    plan : RingPlan
    """
    return RingFrames(traj, plan)


def _first_time(t: np.ndarray, mask: np.ndarray) -> list[float | None]:
    """First time at which ``mask`` (T, B) holds, per member; None if never."""
    hit = mask.any(axis=0)
    first = np.argmax(mask, axis=0)
    return [float(t[first[b]]) if hit[b] else None for b in range(mask.shape[1])]


def _settled_time(t: np.ndarray, mask: np.ndarray) -> list[float | None]:
    """First time from which ``mask`` (T, B) holds at every later frame; None if not at the end."""
    tail = np.flip(np.logical_and.accumulate(np.flip(mask, axis=0), axis=0), axis=0)
    return _first_time(t, tail)


def ring_metrics(
    traj: Trajectory,
    plan: RingPlan,
    radius_tol: float = 0.1,
    spacing_tol: float = 0.1,
    settled_after_s: float = 80.0,
    *,
    speed_tol: float = 0.01,
    hold_s: float = 10.0,
) -> list[dict]:
    """Multi-circle metrics of every batch member (keys of ``metrics.json``).

    Keys
    ----
    planned_ring_counts, final_ring_counts : list of int
        Planned and final agents per ring (nearest radius, final frame).
    rings_complete : bool
        Final counts equal the plan.
    time_rings_complete_s : float or None
        First recorded time from which the counts equal the plan at every
        later frame.
    formed, time_to_form_s : bool, float or None
        The ring-aware "formed" of the module docstring at the final frame,
        and its first time. These replace the single-circle keys of
        :func:`flockform.metrics.formation.summarize`, which compare every agent with
        one circle and would always read "not formed".
    final_ring_mean_radius : list of float
        Mean leader distance of each ring's members (None for an empty ring).
    final_ring_radius_max_error : list of float
        ``max |leader distance − d_Li| / d_Li`` over ring i's members.
    final_leader_distance_max_error, final_spacing_max_error : float
        Ring-aware replacements of the single-circle keys: the largest of the
        relative radius errors, and ``max |adjacent − spacing_i| / spacing_i``.
    fitness_eq15 : float
        Eq. 15 at the final frame with per-ring adjacent distances and each
        agent's own ring radius (replaces the single-circle value).
    min_adjacent_distance_ratio : float
        Smallest per-ring adjacent distance over the frames with
        ``t >= settled_after_s``, divided by d (the paper reports about 0.7 at
        worst); None if no frame is that late.
    min_adjacent_distance_ratio_all_frames : float
        The same over every frame, including the random start.
    final_min_adjacent_distance_ratio : float
        The same at the final frame.
    ring_spacing_d : float
        The common spacing d (divide ``min_inter_agent_distance`` by it for
        the collision margin relative to d).
    rings_settled, settled : bool
        The rings are settled (both keys hold the same value, so that every
        scenario has a ``settled`` key): from some time t_s to the final
        frame, at every recorded frame, every ring holds its planned count,
        every agent is within ``radius_tol·d`` of its ring's radius, every
        per-ring adjacent distance is within ``spacing_tol·d`` of its
        planned spacing, and every agent's speed relative to the leader is at
        most ``speed_tol · d`` per second; and ``t_end − t_s >= hold_s``.
    time_to_settle_s : float or None
        That t_s (None when not settled).
    min_adjacent_distance_ratio_after_settle : float or None
        Smallest per-ring adjacent distance over the frames with
        ``t >= time_to_settle_s``, divided by d (None when not settled).

    Parameters
    ----------
    traj : Trajectory
    plan : RingPlan
    radius_tol : float, optional
    spacing_tol : float, optional
    settled_after_s : float, optional
    speed_tol : float, optional
        Relative speed threshold of ``settled``: speed relative to the leader at most ``speed_tol · d`` per second.
    hold_s : float, optional
        Hold window of ``settled``, s.
    """
    traj.require_whole_swarm("ring_metrics")
    fr = ring_frames(traj, plan)
    d = plan.spacing
    complete = fr.complete(plan)
    formed = fr.formed(plan, radius_tol, spacing_tol)
    t_complete = _settled_time(traj.t, complete)
    t_formed = _first_time(traj.t, formed)
    adj = np.where(np.isnan(fr.adjacent), np.inf, fr.adjacent)
    adj_all = adj.min(axis=(0, 2)) / d
    late = traj.t >= settled_after_s - 1e-9
    adj_late = adj[late].min(axis=(0, 2)) / d if late.any() else None
    adj_final = adj[-1].min(axis=-1) / d
    settled_mask = fr.settled_mask(plan, radius_tol, spacing_tol, relative_speed(traj), speed_tol * d)
    t_settle = held_from(traj.t, settled_mask, hold_s)
    out = []
    for b in range(traj.batch_size):
        ring = fr.ring[-1, b]
        rel_r = np.abs(fr.radius_error[-1, b]) / np.append(plan.radii, np.nan)[ring]
        rel_s = np.abs(fr.spacing_error[-1, b]) / np.append(plan.ring_spacing, np.nan)[ring]
        mean_r, max_r = [], []
        for i in range(plan.n_rings):
            members = ring == i
            mean_r.append(float(np.mean(fr.dist[-1, b, members])) if members.any() else None)
            max_r.append(float(np.max(rel_r[members])) if members.any() else None)
        fit = np.sqrt(np.nansum(fr.spacing_error[-1, b] ** 2) + np.nansum(fr.radius_error[-1, b] ** 2))
        out.append(
            {
                "planned_ring_counts": [int(c) for c in plan.counts],
                "final_ring_counts": [int(c) for c in fr.counts[-1, b]],
                "rings_complete": bool(complete[-1, b]),
                "time_rings_complete_s": t_complete[b],
                "formed": bool(formed[-1, b]),
                "time_to_form_s": t_formed[b],
                "final_ring_mean_radius": mean_r,
                "final_ring_radius_max_error": max_r,
                "final_leader_distance_max_error": float(np.nanmax(rel_r)),
                "final_spacing_max_error": float(np.nanmax(rel_s)) if np.isfinite(rel_s).any() else float("nan"),
                "fitness_eq15": float(fit),
                "fitness_rule": "final-time, per-ring angular adjacency, own ring radius",
                "min_adjacent_distance_ratio": None if adj_late is None else float(adj_late[b]),
                "min_adjacent_distance_ratio_all_frames": float(adj_all[b]),
                "final_min_adjacent_distance_ratio": float(adj_final[b]),
                "ring_spacing_d": d,
                "rings_settled": t_settle[b] is not None,
                "settled": t_settle[b] is not None,
                "time_to_settle_s": t_settle[b],
                "min_adjacent_distance_ratio_after_settle": None if t_settle[b] is None else float(adj[traj.t >= t_settle[b] - 1e-9, b].min() / d),
                "ring_tolerances": {
                    "radius_tol": radius_tol,
                    "spacing_tol": spacing_tol,
                    "relative_to": "d",
                    "settled_after_s": settled_after_s,
                    "speed_tol": speed_tol,
                    "speed_tol_m_per_s": speed_tol * d,
                    "hold_s": hold_s,
                },
            }
        )
    return out
