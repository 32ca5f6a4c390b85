"""The whole run of the single-circle α + γ law in one compiled kernel.

:func:`simulate_fused` integrates eq. 3 with the control law of eq. 4 exactly
as :func:`flockform.engine.simulate` does with its default terms, but the time
loop runs inside numba with batch members spread over threads (``prange``).
It covers what the optimisers need (Sec. II-F): one circle, no obstacles, no
failures, no supervisors. The leader is sampled once per step beforehand, so
every :class:`flockform.leader.Reference` works.

Two loops: for small N (the optimisers' N = 31) each member keeps a pair list
with skin over all its pairs (:func:`flockform.terms.kernels.alpha_member_listed`)
and batch members are claimed by the threads one at a time; from
:data:`flockform.terms.kernels.CELL_MIN_N` agents on, each step rebuilds a cell
list (:mod:`flockform.terms.cells`) and spreads the *agents* over threads, so
B = 1 at large N uses every core.
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from .checks import DIVERGENCE_BOUND, Integrator, check_run_arguments, leader_feedforward, leader_velocity_of_state, resolve_formation
from ..errors import InputError
from ..formation import Formation
from ..law import LawOptions
from ..leader import Reference, Stationary, sample_path
from ..params import BatchParams
from ..state import State
from ..jitcache import JIT_CACHE
from ..terms.alpha_numba import chunks_for, spill_slices
from ..terms.cells import build_cells_into, cell_work, closest_pair_sq, default_max_cells
from ..terms.holes_numba import hole_filling_rows
from ..terms.kernels import CELL_MIN_N, I_HOLE_C, I_R_CUT, PARALLEL_MIN_N, VERLET_SKIN, _cell_rows, alpha_member, alpha_member_listed, gamma_rows, gamma_rows_into, member_coefficients, verlet_work
from ..trajectory import Trajectory

__all__ = ["simulate_fused", "record_slots", "PAIR_SEARCHES"]

PairSearch = Literal["auto", "all", "cells"]
PAIR_SEARCHES: tuple[str, ...] = ("auto", "all", "cells")


@intrinsic
def _fetch_and_increment(typingctx, counter):
    """Atomically ``counter[0] += 1``; returns the value before (``counter``: int64 array of shape (1,))."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64 and counter.ndim == 1):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [context.get_constant(types.intp, 0)])
        return builder.atomic_rmw("add", ptr, context.get_constant(types.int64, 1), "monotonic")

    return types.int64(counter), codegen


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def _closest_pair_sq(q, closest):
    """``min(closest, min_{i<j} ‖q_j − q_i‖²)`` over every pair of ``q`` (shape (N, D)); O(N²)."""
    n, dim = q.shape
    for i in range(n):
        for j in range(i + 1, n):
            sq = 0.0
            for d in range(dim):
                sq += (q[j, d] - q[i, d]) ** 2
            if sq < closest:
                closest = sq
    return closest


@njit(error_model="numpy", inline="always")
def _euler_candidate(qv, pv, ud, dt, semi_implicit):
    """One component of eq. 3's step: ``(q_new, p_new)`` from ``q, p`` and the acceleration ``ud``."""
    if semi_implicit:  # p ← p + dt u; q ← q + dt p_new
        p_new = pv + dt * ud
        return qv + dt * p_new, p_new
    return qv + dt * pv, pv + dt * ud  # explicit Euler: q ← q + dt p_old; p ← p + dt u


@njit(cache=JIT_CACHE, error_model="numpy", parallel=True, nogil=True)
def _run(q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, skin, n_workers):
    """Integrate every member for ``len(slots) − 1`` steps; record where ``slots[k] ≥ 0``.

    A member whose next state would hold a component that is non-finite or
    beyond ``bound`` in magnitude is frozen at its current state; its step
    ``k + 1`` and first such agent go to ``div_step[b]`` and ``div_agent[b]``
    (as :func:`flockform.engine.simulate` does).

    Members are handed out one at a time: each thread runs one worker that
    claims the next unclaimed member (an atomic counter,
    :func:`_fetch_and_increment`) until none is left, so a thread that drew
    cheap members (frozen, or formed early) takes more of them. A member's
    numbers do not depend on which thread runs it (:func:`_run_member`).

    Parameters
    ----------
    q0, p0 : ndarray, shape (B, N, D)
    coeffs : ndarray, shape (B, N_COEFFS)
    leader_q, leader_p : ndarray, shape (K + 1, D)
        Leader position and velocity as the γ term reads them at every step
        time ``k dt`` (``q_r + look p_r``; the velocity of
        :func:`flockform.engine.checks.leader_feedforward` under the robust
        law's feedforward).
    leader_dv : ndarray, shape (K + 1, D)
        Leader velocity increment added to every agent at step k (the robust
        law's feedforward, :func:`flockform.engine.checks.leader_feedforward`);
        zeros otherwise.
    dt : float
    semi_implicit : bool
    look : float
        The α and γ terms read the agents at ``q + look p``: dt for the robust
        law's ``euler_lookahead`` under explicit Euler, else 0.
    slots : ndarray of int, shape (K + 1,)
        Frame index of step k, or −1 when it is not recorded.
    rec_q, rec_p : ndarray, shape (T, B, N, D), filled in place
    pair_from : int
        First step at which the closest pair is tracked; −1 tracks nothing.
    min_pair : ndarray, shape (B,), filled in place
        Smallest distance between two agents over steps ``k >= pair_from``
        (``inf`` when nothing is tracked).
    bound : float
    div_step, div_agent : ndarray of int, shape (B,), filled in place (−1: did not diverge)
    skin : float
        Skin of each member's pair list as a fraction of its range ``r``
        (:func:`flockform.terms.kernels.alpha_member_listed`; 0: every pair
        is tested at every step). The results do not depend on it.
    n_workers : int
        Workers claiming members, one per thread (``numba.get_num_threads()``); the
        results do not depend on it.
    """
    n_batch = q0.shape[0]
    next_member = np.zeros(1, dtype=np.int64)
    for _ in prange(min(n_workers, n_batch)):  # one worker per thread; each claims the next member until none is left
        while True:
            b = _fetch_and_increment(next_member)
            if b >= n_batch:
                break
            _run_member(b, q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, skin)


@njit(error_model="numpy", inline="always")
def _run_member(b, q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, skin):
    """Member ``b`` of :func:`_run`: its whole time loop, on the calling thread."""
    n, dim = q0.shape[1], q0.shape[2]
    n_steps = slots.shape[0] - 1
    q = q0[b].copy()
    p = p0[b].copy()
    q_next = np.empty((n, dim))  # the step is written here and swapped in when it is finite
    p_next = np.empty((n, dim))
    u = np.empty((n, dim))
    qa = np.empty((n, dim))
    work = verlet_work(n, dim)
    g = np.empty(n)
    dv = np.empty(dim)
    c = coeffs[b]
    closest = np.inf
    for k in range(n_steps + 1):
        if slots[k] >= 0:
            rec_q[slots[k], b] = q
            rec_p[slots[k], b] = p
        if pair_from >= 0 and k >= pair_from:
            closest = _closest_pair_sq(q, closest)
        if k == n_steps:
            break
        if div_step[b] >= 0:  # diverged: frozen at its last finite state
            continue
        u[:] = 0.0
        sensed = q
        if look != 0.0:
            for i in range(n):
                for d in range(dim):
                    qa[i, d] = q[i, d] + look * p[i, d]
            sensed = qa
        alpha_member_listed(sensed, p, c, u, skin, work)
        gamma_rows_into(sensed, p, leader_q[k], leader_p[k], c, u, 0, n, g)
        if c[I_HOLE_C] > 0.0:  # the robust law's hole filling (flockform.terms.holes)
            hole_filling_rows(sensed, leader_q[k], c, u)
        for d in range(dim):
            dv[d] = leader_dv[k, d] / dt
        bad = -1
        for i in range(n):
            for d in range(dim):
                q_new, p_new = _euler_candidate(q[i, d], p[i, d], u[i, d] + dv[d], dt, semi_implicit)
                if not (abs(q_new) <= bound and abs(p_new) <= bound):
                    bad = i
                    break
                q_next[i, d] = q_new
                p_next[i, d] = p_new
            if bad >= 0:
                break
        if bad >= 0:
            div_step[b] = k + 1
            div_agent[b] = bad
            continue
        q, q_next = q_next, q
        p, p_next = p_next, p
    min_pair[b] = math.sqrt(closest)


@njit(error_model="numpy", inline="always")
def _cells_work(n, dim, max_cells, n_chunks, n_slices):
    """Work arrays of one member of :func:`_cells_member` (allocated once per call of a driver, or per member)."""
    return (
        np.ones(n, dtype=np.bool_),  # sensed
        np.empty((n, dim)),  # q
        np.empty((n, dim)),  # p
        np.empty((n, dim)),  # qs
        np.empty((n, dim)),  # ps
        np.empty((n, dim)),  # us
        np.empty((n, dim)),  # qa: the positions the α and γ terms read (q + look p), by row
        np.empty((n, dim)),  # qas: the same in the new cell order
        np.zeros((n_slices, n, dim)),  # spill: all zero between steps (rows are reset where they are read)
        np.zeros(n_slices, dtype=np.int64),  # reach
        np.empty(n, dtype=np.int64),  # perm
        np.empty(n, dtype=np.int64),  # perm_s
        np.empty(n_chunks, dtype=np.int64),  # chunk_bad
        cell_work(n, max_cells),  # the α cell list, on q + look p
        cell_work(n, max_cells),  # the closest pair's cell list, on q
        np.empty((2, 27), dtype=np.int64),  # slices of the closest-pair search
    )


@njit(error_model="numpy", inline="always")
def _cells_member(b, q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, max_cells, n_chunks, n_slices, w):
    """Integrate member ``b`` of :func:`_run_cells` (inlined into both drivers; its ``prange`` loops
    spread agents over threads in :func:`_run_cells` and run serially in :func:`_run_cells_members`)."""
    n_batch, n, dim = q0.shape
    n_steps = slots.shape[0] - 1
    sensed, q, p, qs, ps, us, qa, qas, spill, reach, perm, perm_s, chunk_bad, work, work_q, slices = w
    dv = np.empty(dim)  # the leader's velocity increment per step, / dt (feedforward)
    width = (n + n_slices - 1) // n_slices
    chunk = (n + n_chunks - 1) // n_chunks
    for i in range(n):
        perm[i] = i
        for d in range(dim):
            q[i, d] = q0[b, i, d]
            p[i, d] = p0[b, i, d]
    c = coeffs[b]
    closest = np.inf
    side = c[I_R_CUT]
    for k in range(n_steps + 1):
        if slots[k] >= 0:
            for a in range(n):
                for d in range(dim):
                    rec_q[slots[k], b, perm[a], d] = q[a, d]
                    rec_p[slots[k], b, perm[a], d] = p[a, d]
        if pair_from >= 0 and k >= pair_from:
            sq, side = closest_pair_sq(q, sensed, side, max_cells, work_q, slices)
            if np.isnan(sq):  # non-finite positions: every pair, as the reference
                closest = _closest_pair_sq(q, closest)
                side = c[I_R_CUT]
            else:
                if sq < closest:
                    closest = sq
                if sq < 0.25 * side * side:  # start the next step's search at half the side
                    side = max(c[I_R_CUT], 0.5 * side)
        if k == n_steps:
            break
        if div_step[b] >= 0:  # diverged: frozen at its last finite state
            continue
        for a in prange(n):
            for d in range(dim):
                qa[a, d] = q[a, d] + look * p[a, d]
        ok, order, cell_s, starts, dims, coords, hashed = build_cells_into(qa, sensed, c[I_R_CUT], max_cells, work)
        if ok:
            for a in prange(n):  # gather into the new cell order
                j = order[a]
                perm_s[a] = perm[j]
                for d in range(dim):
                    qs[a, d] = q[j, d]
                    ps[a, d] = p[j, d]
                    qas[a, d] = qa[j, d]
        else:  # non-finite positions: every pair, one thread, as the reference
            for a in range(n):
                perm_s[a] = perm[a]
                for d in range(dim):
                    qs[a, d] = q[a, d]
                    ps[a, d] = p[a, d]
                    qas[a, d] = qa[a, d]
                    us[a, d] = 0.0
            alpha_member(qas, ps, sensed, c, us)
        if ok:
            for t in prange(n_slices):  # α, each pair once
                a0 = min(n, t * width)
                reach[t] = _cell_rows(qas, ps, coords, starts, dims, hashed, c, a0, min(n, a0 + width), us, spill[t])
        if c[I_HOLE_C] > 0.0:  # the robust law's hole filling (flockform.terms.holes), one thread
            hole_filling_rows(qas, leader_q[k], c, us)
        for d in range(dim):
            dv[d] = leader_dv[k, d] / dt
        for t in prange(n_chunks):
            a0 = t * chunk
            a1 = min(n, a0 + chunk)
            if ok:
                for a in range(a0, a1):
                    last = min(n_slices - 1, a // width)
                    for s in range(last + 1):
                        if a < reach[s]:
                            for d in range(dim):
                                us[a, d] += spill[s, a, d]
                                spill[s, a, d] = 0.0
            gamma_rows(qas, ps, leader_q[k], leader_p[k], c, us, a0, a1)
            first = n
            for a in range(a0, a1):  # α + γ of row a is us[a]; form the candidate state of eq. 3
                flag = False
                for d in range(dim):
                    qn, pn = _euler_candidate(qs[a, d], ps[a, d], us[a, d] + dv[d], dt, semi_implicit)
                    q[a, d] = qn
                    p[a, d] = pn
                    if not (abs(qn) <= bound and abs(pn) <= bound):
                        flag = True
                if flag and perm_s[a] < first:
                    first = perm_s[a]
            chunk_bad[t] = first
        bad = n
        for t in range(n_chunks):
            bad = min(bad, chunk_bad[t])
        if bad < n:  # freeze at the current state (the gathered rows)
            div_step[b] = k + 1
            div_agent[b] = bad
            q, qs = qs, q
            p, ps = ps, p
        perm, perm_s = perm_s, perm
    min_pair[b] = math.sqrt(closest)


@njit(cache=JIT_CACHE, error_model="numpy", parallel=True)
def _run_cells(q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, max_cells, n_chunks, n_slices):
    """As :func:`_run`, with the α pairs from a cell list and the agents spread over threads.

    Members run one after another. The state is kept in cell order: at every
    step the cell list is rebuilt on the current (previous step's cell-ordered)
    positions (:func:`flockform.terms.cells.build_cells_into`, one thread, into
    work arrays allocated once), then three
    parallel regions over agents: the gather into the new cell order (nearly
    sequential, since agents move little between steps); the half-shell α sums
    (eq. 4, :func:`flockform.terms.kernels._cell_rows`, each pair once) over
    ``n_slices`` slices with a spill array each; and, per chunk of agents, the
    spills added up (and reset to zero, so only the rows a slice reached are
    ever touched), the γ term and the candidate state of eq. 3, written back
    in cell order.
    ``perm[a]`` is the agent index of row ``a``; frames are written at the
    agents' own indices. Work arrays are allocated once per call. A member
    whose candidate state holds a component that is non-finite or beyond
    ``bound`` is frozen, with the step and its lowest such agent in
    ``div_step``, ``div_agent``, as in :func:`_run`. A step whose positions
    are not all finite tests every pair (one thread), as the reference does.

    Parameters
    ----------
    q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent
        As in :func:`_run`. The closest pair, when tracked, comes from cell lists on ``q``
        (:func:`flockform.terms.cells.closest_pair_sq`, side r or larger until a pair is found; every
        pair when a position is not finite): the all-pairs minimum bit for bit.
    max_cells : int
    n_chunks : int
        Agent chunks of the γ and update region (see :func:`flockform.terms.alpha_numba.chunks_for`).
    n_slices : int
        Slices of the α sums (see :func:`flockform.terms.alpha_numba.spill_slices`); the
        results depend on it (round-off), not on the number of threads.
    """
    n_batch, n, dim = q0.shape
    w = _cells_work(n, dim, max_cells, n_chunks, n_slices)
    for b in range(n_batch):
        _cells_member(b, q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, max_cells, n_chunks, n_slices, w)


@njit(cache=JIT_CACHE, error_model="numpy", parallel=True)
def _run_cells_members(q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, max_cells, n_chunks, n_slices, n_workers):
    """:func:`_run_cells` with the *members* spread over threads, each member's agents on one thread.

    For batches of several members at sizes where one member's step is too
    short to share (below :data:`flockform.terms.kernels.PARALLEL_MIN_N`
    agents). Members are claimed one at a time, as in :func:`_run`
    (``n_workers``: one per thread). Every loop of a member runs in the same
    order as in :func:`_run_cells` (none of them is a reduction across
    threads), so the results are the same bit for bit.
    """
    n_batch, n, dim = q0.shape
    next_member = np.zeros(1, dtype=np.int64)
    for _ in prange(min(n_workers, n_batch)):
        while True:
            b = _fetch_and_increment(next_member)
            if b >= n_batch:
                break
            _cells_member(b, q0, p0, coeffs, leader_q, leader_p, leader_dv, dt, semi_implicit, look, slots, rec_q, rec_p, pair_from, min_pair, bound, div_step, div_agent, max_cells, n_chunks, n_slices, _cells_work(n, dim, max_cells, n_chunks, n_slices))


def record_slots(n_steps: int, record_every: int) -> np.ndarray:
    """Frame index of each step ``0..n_steps`` (−1 if not kept), shape ``(n_steps + 1,)``.

    Every ``record_every``-th step and the last are kept, as in :func:`flockform.engine.simulate`.

    Parameters
    ----------
    n_steps : int
    record_every : int
    """
    keep = (np.arange(n_steps + 1) % record_every == 0)
    keep[-1] = True
    slots = np.full(n_steps + 1, -1, dtype=np.int64)
    slots[keep] = np.arange(int(keep.sum()))
    return slots


def _tracked_path(leader: Reference, times: np.ndarray, dt: float, integrator: str) -> np.ndarray:
    """:func:`~flockform.engine.checks.leader_velocity_of_state` at every time of ``times`` (shape (T,)), shape (T, D)."""
    return np.array([leader_velocity_of_state(leader, t, dt, integrator) for t in times], dtype=np.float64).reshape(len(times), leader.dim)


def simulate_fused(
    initial: State,
    params: BatchParams,
    leader: Reference,
    *,
    t_final: float,
    dt: float = 0.1,
    integrator: Integrator = "euler",
    formation: Formation | None = None,
    record_every: int = 1,
    parallel: bool = True,
    pair_search: PairSearch = "auto",
    law: LawOptions = LawOptions(),
    closest_pair_after: float | None = None,
    closest_pair_out: np.ndarray | None = None,
    verlet_skin: float = VERLET_SKIN,
) -> Trajectory:
    """Integrate eq. 3 with the α + γ law of eq. 4 for a batch, in one compiled loop.

    Equal, to round-off, to ``flockform.engine.simulate`` with the default
    terms, no failures and no supervisors (``tests/engine/test_fused.py``).

    Parameters
    ----------
    initial : State
        Initial positions and velocities, shape (B, N, D); every agent alive.
    params : BatchParams
        Per-member parameters, each of shape (B,).
    leader : Reference
        The virtual leader (dimension D), sampled at every step time ``k dt``.
    t_final : float
        End time in seconds; ``round(t_final / dt)`` steps are taken.
    dt : float
        Sampling time.
    integrator : {"euler", "semi-implicit"}
        As in :func:`flockform.engine.simulate`.
    formation : Formation, optional
        Desired geometry (fixed for the whole run); by default ``d_L`` from
        ``params`` and N = number of agents (eq. 8).
    record_every : int
        Keep every k-th step (the first and last are always kept). Use
        ``record_every >= round(t_final / dt)`` to keep only the first and last.
    parallel : bool
        Spread batch members over numba's threads (``numba.set_num_threads``);
        False runs on one thread, for callers that already run one process per core.
    pair_search : {"auto", "all", "cells"}
        ``all`` tests every pair (batch members over threads), ``cells`` uses a
        cell list (agents over threads from
        :data:`flockform.terms.kernels.PARALLEL_MIN_N` agents on; below, the
        members of a batch over threads and a single member on one thread);
        ``auto`` picks ``cells`` from
        :data:`flockform.terms.kernels.CELL_MIN_N` agents on.
    law : LawOptions
        Its ``alpha_sigmoid``, ``leader_sigmoid`` and the robust options
        (``c2_gamma_tangential``, ``alpha_unit_repulsion``,
        ``leader_feedforward``, ``euler_lookahead``, ``hole_filling``) apply (the kernel has no β term
        and no failures; ``hole_filling > 0`` needs D = 2).
    closest_pair_after : float, optional
        Track the smallest distance between two agents at every *step* (not
        only recorded frames) from this time on.
    closest_pair_out : ndarray, shape (B,), optional
        Filled in place with that distance per member (needs
        ``closest_pair_after``).
    verlet_skin : float
        All-pairs loop only: skin of each member's pair list (Verlet list) as
        a fraction of the range ``r``; 0 tests every pair at every step. Speed
        only: the results are the same bit for bit
        (:func:`flockform.terms.kernels.alpha_member_listed`).

    Returns
    -------
    Trajectory
        With ``alive`` all True; its only events are the ``diverged`` events
        of :func:`flockform.engine.simulate`, with the same freezing.
    """
    check_run_arguments(initial, params, leader, t_final, dt, integrator, record_every)
    B, N, D = initial.q.shape
    if not np.all(initial.alive):
        raise InputError("simulate_fused has no failures: every agent of initial.alive must be True")
    formation = resolve_formation(formation, params, B, N)
    if law.hole_filling > 0 and D != 2:
        raise InputError(f"law.hole_filling needs 2-D agents; got dimension {D}")
    if pair_search not in PAIR_SEARCHES:
        raise ValueError(f"pair_search must be one of {PAIR_SEARCHES}; got {pair_search!r}")
    use_cells = pair_search == "cells" or (pair_search == "auto" and N >= CELL_MIN_N)
    if not (np.isfinite(verlet_skin) and verlet_skin >= 0.0):
        raise InputError(f"verlet_skin must be a finite number >= 0 (a fraction of the range r); got {verlet_skin!r}")

    n_steps = int(round(t_final / dt))
    times = np.arange(n_steps + 1) * dt
    leader_q, leader_p = sample_path(leader, times)
    leader_dv = np.zeros_like(leader_p)
    leader_p_read = leader_p
    if law.leader_feedforward:
        read = [leader_feedforward(leader, t, dt, integrator) for t in times]
        leader_p_read = np.array([r[0] for r in read], dtype=np.float64).reshape(n_steps + 1, D)
        leader_dv = np.array([r[1] for r in read], dtype=np.float64).reshape(n_steps + 1, D)
    look = float(dt) if (law.euler_lookahead and integrator == "euler") else 0.0
    slots = record_slots(n_steps, int(record_every))
    kept = slots >= 0
    T = int(kept.sum())
    rec_q = np.empty((T, B, N, D))
    rec_p = np.empty((T, B, N, D))
    coeffs = member_coefficients(params, formation.spacing, formation.d_L, law)
    if (closest_pair_after is None) != (closest_pair_out is None):
        raise InputError("closest_pair_after and closest_pair_out go together: give both or neither")
    if closest_pair_out is not None and closest_pair_out.shape != (B,):
        raise InputError(f"closest_pair_out must have shape ({B},); got {closest_pair_out.shape}")
    pair_from = -1 if closest_pair_after is None else int(np.ceil(closest_pair_after / dt - 1e-9))
    min_pair = np.empty(B)
    div_step = np.full(B, -1, dtype=np.int64)
    div_agent = np.full(B, -1, dtype=np.int64)
    n_threads = numba.get_num_threads()
    n_slices = spill_slices()
    # The cell list below PARALLEL_MIN_N agents: one member's step is too short to share, so a batch
    # spreads its members over the threads instead (the same numbers; _run_cells_members).
    small_cells = use_cells and N < PARALLEL_MIN_N
    by_member = small_cells and B >= 2
    numba.set_num_threads(n_threads if parallel and not (small_cells and not by_member) else 1)
    args = (
        np.ascontiguousarray(initial.q, dtype=np.float64),
        np.ascontiguousarray(initial.p, dtype=np.float64),
        coeffs,
        leader_q + look * leader_p_read,
        leader_p_read,
        leader_dv,
        float(dt),
        integrator == "semi-implicit",
        look,
        slots,
        rec_q,
        rec_p,
        pair_from,
        min_pair,
    )
    # Members are claimed by the threads one at a time (_run, _run_cells_members): their costs
    # differ (a diverged member is frozen, a forming one rebuilds its pair list more often).
    try:
        if by_member:
            _run_cells_members(*args, DIVERGENCE_BOUND, div_step, div_agent, default_max_cells(N), chunks_for(N), n_slices, numba.get_num_threads())
        elif use_cells:
            _run_cells(*args, DIVERGENCE_BOUND, div_step, div_agent, default_max_cells(N), chunks_for(N), n_slices)
        else:
            _run(*args, DIVERGENCE_BOUND, div_step, div_agent, float(verlet_skin), numba.get_num_threads())
    finally:
        numba.set_num_threads(n_threads)
    if closest_pair_out is not None:
        closest_pair_out[:] = min_pair
    return Trajectory(
        t=times[kept],
        q=rec_q,
        p=rec_p,
        alive=np.ones((T, B, N), dtype=bool),
        leader_q=leader_q[kept],
        leader_p=leader_p[kept],
        leader_p_tracked=leader_p[kept] if isinstance(leader, Stationary) else _tracked_path(leader, times[kept], dt, integrator),
        d_L=np.broadcast_to(formation.d_L, (T, B)).copy(),
        spacing=np.broadcast_to(formation.spacing, (T, B)).copy(),
        n_agents=np.broadcast_to(formation.n_agents, (T, B)).copy(),
        params=params,
        dt=float(dt),
        stride=int(record_every),
        events=[
            {"time_s": float(div_step[b] * dt), "batch": int(b), "kind": "diverged", "agent": int(div_agent[b])}
            for b in np.flatnonzero(div_step >= 0)
        ],
    )
