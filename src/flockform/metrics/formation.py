"""Formation quality metrics: leader distances, adjacent distances, eq. 15, RMSE.

All functions take arrays with a leading time axis and a batch axis, and use an
``alive`` mask: failed agents are excluded. Quantities that depend on the
number of alive agents are padded with NaN to a fixed width N.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..trajectory import Trajectory
from ..errors import InputError

__all__ = [
    "AdjacencyRule",
    "ADJACENCY_RULES",
    "leader_distances",
    "frame_blocks",
    "FRAME_BLOCK_AGENT_FRAMES",
    "pairwise_distances",
    "adjacent_distances",
    "fitness_eq15",
    "distance_rmse",
    "min_inter_agent_distance",
    "TREE_MIN_N",
    "closest_pair_per_frame",
    "formed_mask",
    "time_to_form",
    "SettleTolerances",
    "relative_speed_max",
    "hold_mask",
    "settle_time",
    "settled_mask",
    "time_to_settle",
    "FormationSummary",
    "summarize",
]

#: The adjacency rules of :func:`adjacent_distances`: the one list of them.
ADJACENCY_RULES: tuple[str, ...] = ("shortest", "angular")
AdjacencyRule = Literal[ADJACENCY_RULES]


def _check_qa(q: np.ndarray, alive: np.ndarray) -> None:
    if q.ndim < 2 or q.shape[-1] not in (2, 3):
        raise InputError(f"q must have shape (..., N, D) with D in {{2, 3}}; got {q.shape}")
    if alive.shape != q.shape[:-1]:
        raise InputError(f"alive must have shape {q.shape[:-1]}; got {alive.shape}")


def leader_distances(q: np.ndarray, q_r: np.ndarray, alive: np.ndarray | None = None) -> np.ndarray:
    """Euclidean distance of each agent to the leader, NaN for failed agents.

    Parameters
    ----------
    q : ndarray, shape (..., N, D)
    q_r : ndarray, shape (..., D), broadcastable against ``q[..., 0, :]``
    alive : ndarray of bool, shape (..., N), optional

    Returns
    -------
    ndarray, shape (..., N)
    """
    q = np.asarray(q, dtype=float)
    alive = np.ones(q.shape[:-1], dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
    _check_qa(q, alive)
    dist = np.linalg.norm(q - np.asarray(q_r, dtype=float)[..., None, :], axis=-1)
    return np.where(alive, dist, np.nan)


def pairwise_distances(q: np.ndarray, alive: np.ndarray | None = None) -> np.ndarray:
    """Distances of all pairs, ``inf`` on the diagonal and for failed agents.

    Parameters
    ----------
    q : ndarray, shape (..., N, D)
    alive : ndarray of bool, shape (..., N), optional

    Returns
    -------
    ndarray, shape (..., N, N)
    """
    q = np.asarray(q, dtype=float)
    alive = np.ones(q.shape[:-1], dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
    _check_qa(q, alive)
    diff = q[..., None, :, :] - q[..., :, None, :]
    dist = np.sqrt(np.einsum("...d,...d->...", diff, diff))
    n = q.shape[-2]
    valid = alive[..., None, :] & alive[..., :, None] & ~np.eye(n, dtype=bool)
    return np.where(valid, dist, np.inf)


#: From this many agents on, the pair metrics (``shortest`` adjacency, minimum
#: inter-agent distance) use a k-d tree per frame, O(N log N) time and O(N)
#: memory, instead of the (N, N) distance matrices.
TREE_MIN_N = 256


def _frames(q: np.ndarray, alive: np.ndarray):
    """Yield ``(index, q_frame, alive_frame)`` over every leading index of ``q`` (shape (..., N, D))."""
    for idx in np.ndindex(q.shape[:-2]):
        yield idx, q[idx], alive[idx]


def _shortest_frame_tree(q: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """The ``n_alive`` shortest pair distances of one frame, ascending, via a k-d tree.

    Exact: the k nearest neighbours of every agent give at least ``n`` distinct
    candidate pairs; the ``n``-th shortest candidate ``δ`` bounds the ``n``-th
    shortest of all pairs from above, so every pair within ``δ`` (one
    ``query_pairs`` call) contains the ``n`` shortest.

    Parameters
    ----------
    q : ndarray, shape (N, D)
    alive : ndarray of bool, shape (N,)

    Returns
    -------
    ndarray, shape (n_alive,) (one entry when two are alive, none below two)
    """
    from scipy.spatial import cKDTree

    pts = q[alive]
    n = pts.shape[0]
    want = 1 if n == 2 else n
    if n < 2:
        return np.empty(0)
    if not np.all(np.isfinite(pts)):
        dist = pairwise_distances(pts[None])[0]
        iu = np.triu_indices(n, k=1)
        return np.sort(dist[iu])[:want]
    tree = cKDTree(pts)
    k = min(n - 1, 4)
    while True:
        d, j = tree.query(pts, k=k + 1)
        i = np.repeat(np.arange(n), k)
        j = j[:, 1:].ravel()
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        keys, first = np.unique(lo.astype(np.int64) * n + hi, return_index=True)
        if keys.size >= want or k == n - 1:
            break
        k = min(n - 1, 2 * k)
    cand = np.sort(d[:, 1:].ravel()[first])
    delta = cand[want - 1]
    pairs = tree.query_pairs(delta * (1.0 + 1e-12) + 1e-300, output_type="ndarray")
    diff = pts[pairs[:, 1]] - pts[pairs[:, 0]]
    dist = np.sqrt(np.einsum("pd,pd->p", diff, diff))
    return np.sort(dist)[:want]


@functools.lru_cache(maxsize=16)
def _upper_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, k=1)``, kept per n (eq. 15 asks for it every generation); read-only."""
    lo, hi = np.triu_indices(n, k=1)
    lo.setflags(write=False)
    hi.setflags(write=False)
    return lo, hi


def _shortest(q: np.ndarray, alive: np.ndarray) -> np.ndarray:
    n = q.shape[-2]
    if n >= TREE_MIN_N:
        out = np.full(q.shape[:-1], np.nan)
        for idx, qf, af in _frames(q, alive):
            vals = _shortest_frame_tree(qf, af)
            out[idx][: vals.size] = vals
        return out
    lo, hi = _upper_pairs(n)
    # the pairs i < j of pairwise_distances, and only those (np.take: the same gather as q[..., hi, :], faster)
    diff = np.take(q, hi, axis=-2) - np.take(q, lo, axis=-2)
    upper = np.sqrt(np.einsum("...d,...d->...", diff, diff))
    upper = np.where(np.take(alive, lo, axis=-1) & np.take(alive, hi, axis=-1), upper, np.inf)
    flat = np.sort(upper, axis=-1)[..., :n]
    n_alive = alive.sum(axis=-1)
    keep = np.arange(n) < n_alive[..., None]
    # with two agents there is one pair only: the polygon has one side.
    keep &= ~((n_alive[..., None] == 2) & (np.arange(n) >= 1))
    return np.where(keep & np.isfinite(flat), flat, np.nan)


def _angular(q: np.ndarray, q_r: np.ndarray, alive: np.ndarray) -> np.ndarray:
    rel = q[..., :2] - np.asarray(q_r, dtype=float)[..., None, :2]
    angle = np.where(alive, np.arctan2(rel[..., 1], rel[..., 0]), np.inf)
    order = np.argsort(angle, axis=-1)
    qs = np.take_along_axis(q, order[..., None], axis=-2)
    n_alive = alive.sum(axis=-1)
    n = q.shape[-2]
    idx = np.arange(n)
    nxt = np.where(idx + 1 < n_alive[..., None], idx + 1, 0)
    q_next = np.take_along_axis(qs, nxt[..., None], axis=-2)
    gap = np.linalg.norm(q_next - qs, axis=-1)
    keep = idx < n_alive[..., None]
    keep &= ~((n_alive[..., None] == 2) & (idx >= 1))
    return np.where(keep, gap, np.nan)


def adjacent_distances(q: np.ndarray, alive: np.ndarray | None = None, rule: AdjacencyRule = "shortest", q_r: np.ndarray | None = None) -> np.ndarray:
    """Distances between adjacent agents, one per alive agent, NaN-padded.

    Two rules (reading 9, docs/readings.md):

    ``shortest``
        the N shortest of the N(N−1)/2 pairwise distances among the N alive
        agents (the paper's text below eq. 14);
    ``angular``
        agents sorted by their angle around the leader (in the x–y plane),
        and the distance from each to the next, cyclically. Needs ``q_r``.

    Parameters
    ----------
    q : ndarray, shape (..., N, D)
    alive : ndarray of bool, shape (..., N), optional
    rule : {"shortest", "angular"}
    q_r : ndarray, shape (..., D), required for ``angular``

    Returns
    -------
    ndarray, shape (..., N)
        The first ``n_alive`` entries are valid (one only when two agents are
        alive), the rest NaN.
    """
    q = np.asarray(q, dtype=float)
    alive = np.ones(q.shape[:-1], dtype=bool) if alive is None else np.asarray(alive, dtype=bool)
    _check_qa(q, alive)
    if rule == "shortest":
        return _shortest(q, alive)
    if rule == "angular":
        if q_r is None:
            raise InputError("the angular adjacency rule needs the leader position q_r")
        return _angular(q, q_r, alive)
    raise InputError(f"rule must be one of {ADJACENCY_RULES}; got {rule!r}")


def _window_mask(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    if window is None:
        mask = np.zeros(t.shape, dtype=bool)
        mask[-1] = True
        return mask
    lo, hi = window
    if not lo <= hi:
        raise InputError(f"time window must satisfy start <= end; got {window!r}")
    mask = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    if not mask.any():
        raise InputError(f"time window {window!r} contains no recorded frame (t in [{t[0]}, {t[-1]}])")
    return mask


def fitness_eq15(traj: Trajectory, window: tuple[float, float] | None = None, rule: AdjacencyRule = "shortest") -> np.ndarray:
    """Cost of eq. 15: ``sqrt(Σ_i Σ_j (d_ij − d)² + (d_Lij − d_L)²)`` per batch member.

    Parameters
    ----------
    traj : Trajectory
    window : (float, float), optional
        Time window ``[start, end]`` of the frames summed over; by default
        only the final frame (reading 9, docs/readings.md: the paper's costs fit a final-time
        evaluation).
    rule : {"shortest", "angular"}
        How adjacent distances d_ij are chosen.

    Returns
    -------
    ndarray, shape (B,)
        ``+inf`` for a member that diverged (:attr:`Trajectory.diverged`) or
        whose alive agents hold a non-finite position in the window: a blown-up
        run is the worst possible score, never a good one.
    """
    traj.require_whole_swarm("fitness_eq15")
    mask = _window_mask(traj.t, window)
    q = traj.q[mask]
    alive = traj.alive[mask]
    q_r = np.broadcast_to(traj.leader_q[mask][:, None, :], q.shape[:2] + (q.shape[-1],))
    adj = adjacent_distances(q, alive, rule, q_r)
    dl = leader_distances(q, q_r, alive)
    e_adj = np.nansum((adj - traj.spacing[mask][..., None]) ** 2, axis=(0, 2))
    e_lead = np.nansum((dl - traj.d_L[mask][..., None]) ** 2, axis=(0, 2))
    # nansum skips the NaN padding of failed agents; a non-finite state must not be skipped.
    non_finite = ~np.all(np.isfinite(np.where(alive[..., None], q, 0.0)), axis=(0, 2, 3))
    return np.where(non_finite | traj.diverged, np.inf, np.sqrt(e_adj + e_lead))


def distance_rmse(traj: Trajectory, rule: AdjacencyRule = "angular") -> tuple[np.ndarray, np.ndarray]:
    """RMSE over the alive agents of both distance errors, per frame.

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    rule : {"shortest", "angular"}, optional
        How adjacent distances are chosen (:func:`adjacent_distances`).

    Returns
    -------
    leader_rmse, spacing_rmse : ndarray, shape (T, B)
        ``sqrt(mean_i (‖q_i − q_r‖ − d_L)²)`` and
        ``sqrt(mean_i (d_i − d)²)`` with adjacent distances by ``rule``.
    """
    traj.require_whole_swarm("distance_rmse")
    q_r = np.broadcast_to(traj.leader_q[:, None, :], traj.q.shape[:2] + (traj.q.shape[-1],))
    dl = leader_distances(traj.q, q_r, traj.alive)
    adj = adjacent_distances(traj.q, traj.alive, rule, q_r)
    lead = np.sqrt(np.nanmean((dl - traj.d_L[..., None]) ** 2, axis=-1))
    spac = np.sqrt(np.nanmean((adj - traj.spacing[..., None]) ** 2, axis=-1))
    return lead, spac


def closest_pair_per_frame(q: np.ndarray, alive: np.ndarray, chunk_bytes: int = 256 * 2**20) -> np.ndarray:
    """Smallest distance between two alive agents at every frame, ``inf`` when fewer than two.

    Below :data:`TREE_MIN_N` agents, frames are processed in chunks of at most
    about ``chunk_bytes`` of pair arrays, so memory stays ``O(B N²)`` instead of
    ``O(T B N²)``; from :data:`TREE_MIN_N` on, a k-d tree nearest-neighbour
    query per frame keeps it ``O(N)``.

    Parameters
    ----------
    q : ndarray, shape (T, B, N, D)
    alive : ndarray of bool, shape (T, B, N)
    chunk_bytes : int, optional
        Memory budget of one chunk of frames.

    Returns
    -------
    ndarray, shape (T, B)
    """
    T, B, N, D = q.shape
    if N >= TREE_MIN_N:
        return _closest_pair_tree(q, alive)
    per_frame = max(8 * B * N * N * (D + 3), 1)
    step = max(1, chunk_bytes // per_frame)
    return np.concatenate([pairwise_distances(q[i:i + step], alive[i:i + step]).min(axis=(2, 3)) for i in range(0, T, step)])


def _closest_pair_tree(q: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """:func:`closest_pair_per_frame` by a k-d tree nearest-neighbour query per frame: O(N log N) time, O(N) memory.

    Parameters
    ----------
    q : ndarray, shape (T, B, N, D)
    alive : ndarray of bool, shape (T, B, N)

    Returns
    -------
    ndarray, shape (T, B)
    """
    from scipy.spatial import cKDTree

    T, B = q.shape[:2]
    out = np.full((T, B), np.inf)
    for t in range(T):
        for b in range(B):
            pts = q[t, b][alive[t, b]]
            if pts.shape[0] < 2:
                continue
            if not np.all(np.isfinite(pts)):
                out[t, b] = float(pairwise_distances(pts[None])[0].min())
                continue
            d, _ = cKDTree(pts).query(pts, k=2)
            out[t, b] = float(d[:, 1].min())
    return out


def min_inter_agent_distance(traj: Trajectory) -> np.ndarray:
    """Smallest distance between two alive agents over all frames, shape (B,); see :func:`closest_pair_per_frame`.

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).

    Returns
    -------
    ndarray, shape (B,)
    """
    traj.require_whole_swarm("min_inter_agent_distance")
    return closest_pair_per_frame(traj.q, traj.alive).min(axis=0)


#: Agent-frames (frames × members × agents) per block of the per-frame metrics:
#: :func:`formed_mask` and :func:`relative_speed_max` work a block of frames at
#: a time, so their temporaries stay a few MB at any run length (memory that
#: is reused instead of fresh pages for every array of a long run).
FRAME_BLOCK_AGENT_FRAMES = 1 << 17


def frame_blocks(traj: Trajectory) -> list[slice]:
    """Slices of consecutive frames of ``traj``, each of at most :data:`FRAME_BLOCK_AGENT_FRAMES` agent-frames (at least one frame).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).

    Returns
    -------
    list of slice
        Covering frames ``0 .. T − 1`` in order.
    """
    T, B, N = traj.q.shape[:3]
    step = max(1, FRAME_BLOCK_AGENT_FRAMES // max(1, B * N))
    return [slice(k, min(T, k + step)) for k in range(0, T, step)]


def formed_mask(traj: Trajectory, radius_tol: float = 0.02, spacing_tol: float = 0.05) -> np.ndarray:
    """Whether the polygon is formed at each frame, shape (T, B).

    Formed means every alive agent is within ``radius_tol`` (relative) of d_L
    and every angular gap is within ``spacing_tol`` (relative) of d(t).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    radius_tol : float, optional
        Relative tolerance on every agent–leader distance, in (0, 1).
    spacing_tol : float, optional
        Relative tolerance on every angular gap, in (0, 1).

    Returns
    -------
    ndarray of bool, shape (T, B)
    """
    traj.require_whole_swarm("formed_mask")
    if not (0 < radius_tol < 1 and 0 < spacing_tol < 1):
        raise InputError(f"radius_tol and spacing_tol must be in (0, 1); got {radius_tol}, {spacing_tol}")
    out = np.empty(traj.q.shape[:2], dtype=bool)
    for f in frame_blocks(traj):
        q, alive = traj.q[f], traj.alive[f]
        q_r = np.broadcast_to(traj.leader_q[f, None, :], q.shape[:2] + (q.shape[-1],))
        dl = leader_distances(q, q_r, alive)
        adj = adjacent_distances(q, alive, "angular", q_r)
        d_L, d = traj.d_L[f, :, None], traj.spacing[f, :, None]
        rad_ok = np.all(~alive | (np.abs(dl - d_L) <= radius_tol * d_L), axis=-1)
        gap_ok = np.all(np.isnan(adj) | (np.abs(adj - d) <= spacing_tol * d), axis=-1)
        out[f] = rad_ok & gap_ok
    return out


def time_to_form(traj: Trajectory, after: float = 0.0, **tolerances) -> np.ndarray:
    """First frame time ``>= after`` at which the formation is formed; NaN if never. Shape (B,).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    after : float, optional
        Earliest time counted, s.
    **tolerances
        ``radius_tol`` and ``spacing_tol`` of :func:`formed_mask`.

    Returns
    -------
    ndarray, shape (B,)
    """
    formed = formed_mask(traj, **tolerances) & (traj.t >= after - 1e-9)[:, None]
    first = np.argmax(formed, axis=0)
    return np.where(formed.any(axis=0), traj.t[first], np.nan)


@dataclass(frozen=True)
class SettleTolerances:
    """Tolerances of the settled-formation metric.

    Attributes
    ----------
    radius_tol : float
        Relative tolerance on every alive agent's leader distance, ``|‖q_i − q_r‖ − d_L| <= radius_tol d_L``.
    spacing_tol : float
        Relative tolerance on every angular gap, ``|d_i − d| <= spacing_tol d``.
    speed_tol : float
        Relative speed threshold: ``max_i ‖p_i − p_r‖ <= speed_tol · d_L / (1 s)``,
        i.e. no alive agent moves, relative to the leader, by more than
        ``speed_tol`` of the ring radius per second (0.05 m/s at d_L = 5 m
        with the default 0.01).
    hold_s : float
        Hold window: every condition must hold at every recorded frame of a
        window of this many seconds.
    """

    radius_tol: float = 0.02
    spacing_tol: float = 0.05
    speed_tol: float = 0.01
    hold_s: float = 5.0

    def __post_init__(self) -> None:
        for name in ("radius_tol", "spacing_tol", "speed_tol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v < 1):
                raise InputError(f"{name} must be in (0, 1); got {v!r}")
        if not (np.isfinite(self.hold_s) and self.hold_s >= 0):
            raise InputError(f"hold_s must be finite and >= 0; got {self.hold_s!r}")


def relative_speed_max(traj: Trajectory) -> np.ndarray:
    """Largest speed of an alive agent relative to the leader, ``max_i ‖p_i − p_r‖``, shape (T, B).

    ``p_r`` is the trajectory's ``leader_p_tracked``: the leader velocity that
    matches the agents' velocity state under the run's scheme of eq. 3 (under
    semi-implicit Euler the leader's velocity over the step before the frame,
    as an agent's velocity there is the one it moved with over that step).
    NaN where no agent is alive.

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    """
    traj.require_whole_swarm("relative_speed_max")
    out = np.empty(traj.q.shape[:2])
    for f in frame_blocks(traj):
        rel = np.linalg.norm(traj.p[f] - traj.leader_p_tracked[f, None, None, :], axis=-1)
        out[f] = np.where(traj.alive[f], rel, -np.inf).max(axis=-1)
    return np.where(np.isfinite(out), out, np.nan)


def hold_mask(ok: np.ndarray, t: np.ndarray, hold_s: float) -> np.ndarray:
    """Whether ``ok`` has held at every frame of the last ``hold_s`` seconds, shape (T, ...).

    ``held[k]`` is True when ``ok`` is True at every frame ``j <= k`` with
    ``t[j] >= t[k] − hold_s`` and the uninterrupted run of True frames that
    ends at ``k`` started at least ``hold_s`` seconds before ``t[k]`` (so a
    window that reaches back before the first frame does not count). With
    ``hold_s = 0`` it equals ``ok``.

    Parameters
    ----------
    ok : ndarray of bool, shape (T, ...)
    t : ndarray, shape (T,), increasing frame times
    hold_s : float, >= 0

    Returns
    -------
    ndarray of bool, shape (T, ...)
    """
    ok = np.asarray(ok, dtype=bool)
    t = np.asarray(t, dtype=float)
    if ok.shape[:1] != t.shape:
        raise InputError(f"ok must have a leading time axis of length {t.shape[0]}; got {ok.shape}")
    start = _run_start(ok, t)
    return ok & (t.reshape((-1,) + (1,) * (ok.ndim - 1)) - start >= hold_s - 1e-9)


def _run_start(ok: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Time at which the uninterrupted run of True frames ending at each frame began (NaN where not ok)."""
    idx = np.arange(ok.shape[0]).reshape((-1,) + (1,) * (ok.ndim - 1))
    last_false = np.maximum.accumulate(np.where(ok, -1, idx), axis=0)
    first_ok = last_false + 1
    start = t[np.minimum(first_ok, ok.shape[0] - 1)]
    return np.where(ok, start, np.nan)


def settle_time(ok: np.ndarray, t: np.ndarray, hold_s: float) -> np.ndarray:
    """Time from which ``ok`` holds until the last frame, if that run lasts >= ``hold_s``; else NaN.

    This is the reusable core of ``time_to_settle_s`` (single circle) and of
    ring metrics: the start of the final uninterrupted run of True frames,
    counted only when the run covers the hold window.

    Parameters
    ----------
    ok : ndarray of bool, shape (T, ...)
    t : ndarray, shape (T,)
    hold_s : float

    Returns
    -------
    ndarray, shape ``ok.shape[1:]``
    """
    held = hold_mask(ok, t, hold_s)
    start = _run_start(np.asarray(ok, dtype=bool), np.asarray(t, dtype=float))
    return np.where(held[-1], start[-1], np.nan)


def settled_mask(traj: Trajectory, tol: SettleTolerances = SettleTolerances()) -> np.ndarray:
    """Whether the formation is settled at each frame, shape (T, B).

    Settled at frame k means: at every frame of the hold window ending at k,
    the polygon is formed (:func:`formed_mask` with ``tol.radius_tol`` and
    ``tol.spacing_tol``) *and* every alive agent's speed relative to the
    leader is at most ``tol.speed_tol · d_L`` per second.

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    tol : SettleTolerances, optional
        Tolerances of the settled metric (default: :class:`SettleTolerances` ()).
    """
    ok = formed_mask(traj, tol.radius_tol, tol.spacing_tol)
    speed = relative_speed_max(traj)
    ok &= speed <= tol.speed_tol * traj.d_L
    return hold_mask(ok, traj.t, tol.hold_s)


def time_to_settle(traj: Trajectory, tol: SettleTolerances = SettleTolerances()) -> np.ndarray:
    """Time from which the formation stays settled until the end of the run, shape (B,); NaN if not settled at the end.

    The start of the final uninterrupted run of frames at which the formed and
    speed conditions of :func:`settled_mask` hold, provided that run lasts at
    least ``tol.hold_s`` (so it is NaN exactly when the run is not settled at
    its final frame).

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    tol : SettleTolerances, optional
        Tolerances of the settled metric (default: :class:`SettleTolerances` ()).
    """
    ok = formed_mask(traj, tol.radius_tol, tol.spacing_tol)
    ok &= relative_speed_max(traj) <= tol.speed_tol * traj.d_L
    return settle_time(ok, traj.t, tol.hold_s)


@dataclass(frozen=True)
class FormationSummary:
    """Headline metrics of one batch member (the keys of ``metrics.json``).

    ``status`` is ``"diverged"`` when the member's state left the finite range
    (``diverged_at_s`` and ``diverged_agent`` say when and which agent first;
    both None otherwise), else ``"ok"``. A diverged member is never ``formed``
    and its ``fitness_eq15`` is +inf.
    """

    status: str
    diverged_at_s: float | None
    diverged_agent: int | None
    formed: bool
    time_to_form_s: float | None
    settled: bool
    time_to_settle_s: float | None
    final_alive: int
    final_leader_distance_max_error: float
    final_spacing_max_error: float
    fitness_eq15: float
    fitness_rule: str
    min_inter_agent_distance: float

    def to_dict(self) -> dict:
        """The summary as a plain dict (the keys of metrics.json)."""
        return dict(vars(self))


def summarize(traj: Trajectory, rule: AdjacencyRule = "shortest", tol: SettleTolerances = SettleTolerances()) -> list[FormationSummary]:
    """Headline metrics of every batch member, computed once for the batch.

    ``formed`` is the :func:`formed_mask` at the final frame; ``settled`` is
    :func:`settled_mask` at the final frame (formed and at rest relative to
    the leader for the last ``hold_s`` seconds) and ``time_to_settle_s`` the
    time from which it stays settled (:func:`time_to_settle`); the relative
    maximum errors are ``max_i |‖q_i − q_r‖ − d_L| / d_L`` and
    ``max_i |d_i − d| / d`` (angular adjacency) at the final frame.

    Parameters
    ----------
    traj : Trajectory
        Shapes (T, B, N, D).
    rule : {"shortest", "angular"}, optional
        Adjacency rule of the eq. 15 fitness (:func:`fitness_eq15`).
    tol : SettleTolerances, optional
        Tolerances of ``settled`` and ``time_to_settle_s`` (default: :class:`SettleTolerances` ()).

    Returns
    -------
    list of FormationSummary, length B
    """
    q_r = np.broadcast_to(traj.leader_q[-1], (traj.batch_size, traj.q.shape[-1]))
    q, alive = traj.q[-1], traj.alive[-1]
    dl = leader_distances(q, q_r, alive)
    adj = adjacent_distances(q, alive, "angular", q_r)
    d_L, d = traj.d_L[-1], traj.spacing[-1]
    lead_err = np.nanmax(np.abs(dl - d_L[:, None]), axis=1) / d_L
    spac_err = np.nanmax(np.abs(adj - d[:, None]), axis=1) / d
    formed_final = formed_mask(traj)[-1]
    ttf = time_to_form(traj)
    tts = time_to_settle(traj, tol)
    fit = fitness_eq15(traj, rule=rule)
    min_dist = min_inter_agent_distance(traj)
    div_t, div_agent = traj.divergence
    return [
        FormationSummary(
            status="diverged" if np.isfinite(div_t[b]) else "ok",
            diverged_at_s=float(div_t[b]) if np.isfinite(div_t[b]) else None,
            diverged_agent=int(div_agent[b]) if np.isfinite(div_t[b]) else None,
            formed=bool(formed_final[b]) and not np.isfinite(div_t[b]),
            time_to_form_s=None if np.isnan(ttf[b]) else float(ttf[b]),
            settled=bool(np.isfinite(tts[b])),
            time_to_settle_s=None if np.isnan(tts[b]) else float(tts[b]),
            final_alive=int(alive[b].sum()),
            final_leader_distance_max_error=float(lead_err[b]),
            final_spacing_max_error=float(spac_err[b]),
            fitness_eq15=float(fit[b]),
            fitness_rule=f"final-time, adjacency={rule}",
            min_inter_agent_distance=float(min_dist[b]),
        )
        for b in range(traj.batch_size)
    ]
