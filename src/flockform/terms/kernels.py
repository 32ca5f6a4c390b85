"""Compiled per-member kernels of the α and γ terms of eq. 4.

Each kernel works on one batch member (arrays of shape ``(N, D)``) and *adds*
its accelerations to ``out``; the batch-parallel loops live in
:mod:`flockform.terms.alpha_numba` and :mod:`flockform.engine.fused`. The formulas are
those of :func:`flockform.terms.control.alpha_law` and
:class:`flockform.terms.control.GammaTerm`, written out as scalars.

Two ways to find the pairs of the α term:

* :func:`alpha_member` tests every unordered pair once (``+f`` on i, ``−f`` on
  j), the law pair by pair; :func:`alpha_member_listed` gives the same sums
  bit for bit from a per-member pair list with skin (a Verlet list, reused
  while the agents move little) and block evaluation of the law: the fused
  loop of small N (the optimisers');
* :func:`alpha_cells` / :func:`alpha_cells_parallel` find the neighbours within
  ``r`` with the cell list of :mod:`flockform.terms.cells`: ``O(N)`` work per
  step. Each pair is evaluated once (a half shell, :func:`_cell_rows`); the
  share of the later agent of a pair goes to a spill array per slice of
  agents, so slices can run on different threads without write conflicts.

Per-member scalar parameters travel as one float vector whose layout is given
by the ``I_*`` indices below (built by :func:`member_coefficients`); the
reciprocals the kernels need (1/ε, 1/r_α, 1/(1 − h)) are precomputed there, so
a pair costs two square roots and one division, and the ramp of ρ_h is a
polynomial (:func:`ramp_bump`) instead of a call to ``cos``. Every kernel uses numba's
``error_model="numpy"`` (a division by zero gives inf/NaN, as in NumPy, with no
per-division check) and no ``fastmath``: the results equal the NumPy reference
to round-off (``tests/engine/test_fused.py``).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from ..geometry import interaction_range
from .control import RADIAL_DELTA_SQ
from ..law import LawOptions
from ..params import BatchParams
from ..potentials import sigma_norm_scalar, sigmoid_offset
from .cells import build_cells, neighbour_slices
from ..jitcache import JIT_CACHE

__all__ = [
    "member_coefficients",
    "alpha_member",
    "alpha_member_listed",
    "verlet_work",
    "VERLET_SKIN",
    "alpha_cells",
    "alpha_cells_parallel",
    "gamma_member",
    "gamma_rows",
    "gamma_rows_into",
    "N_COEFFS",
    "CELL_MIN_N",
    "PARALLEL_MIN_N",
]

# Layout of the per-member coefficient vector.
I_EPS, I_D_ALPHA, I_R_ALPHA, I_R_SQ, I_A, I_B, I_H, I_C1A, I_C2A, I_C_OFF = range(10)
I_EPS_L, I_D_ALPHA_L, I_A_L, I_B_L, I_A_SIGMA_L, I_C_L, I_C1G, I_C2G = range(10, 18)
# Law switches (flockform.law): the α sigmoid's divisor w and the leader sigmoid's divisor.
I_ALPHA_W, I_L_DIV = 18, 19
# Precomputed for the kernels: 1/ε, 1/r_α, 1/(1 − h), the Euclidean pre-test range, 1/w.
I_INV_EPS, I_INV_R_ALPHA, I_INV_1MH, I_R_CUT, I_INV_ALPHA_W = range(20, 25)
# Tangential leader damping of the robust law (< 0: the paper's isotropic damping).
I_C2G_T = 25
# Robust α repulsion gain g = d/sqrt(1 + ε d²) (<= 0: eq. 5's σ-gradient).
I_REP_G = 26
# Hole filling of the robust law (flockform.terms.holes): the gain c_h (0: off), d_L and the range r.
I_HOLE_C, I_D_L, I_R = 27, 28, 29
N_COEFFS = 30

#: From this many agents on, the α kernels use the cell list instead of
#: testing every pair (the crossover measured by ``benchmarks/bench_scale.py``).
CELL_MIN_N = 192

#: From this many agents on, the cell-list kernels spread agents over threads;
#: below, a step is too short to pay for waking the thread team (which, on
#: cores shared with other processes, can cost milliseconds per region).
PARALLEL_MIN_N = 4096

_JIT = dict(cache=JIT_CACHE, error_model="numpy", nogil=True)

#: Relative slack on the Euclidean pre-test ``‖q_j − q_i‖² < r²``; the exact
#: cut-off is then the bump's own ``z / r_α > 1`` test, as in eq. 6.
_CUTOFF_SLACK = 1.0 + 1e-9

_RADIAL_DELTA_SQ = RADIAL_DELTA_SQ


@intrinsic
def _trailing_zeros(typingctx, word):
    """The number of trailing zero bits of an unsigned integer (LLVM's ``cttz``; one instruction)."""
    if not isinstance(word, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 0))

    return word(word), codegen


def member_coefficients(params: BatchParams, spacing: np.ndarray, d_L: np.ndarray, law: LawOptions = LawOptions()) -> np.ndarray:
    """Per-member scalars of the α and γ terms, shape ``(B, N_COEFFS)``.

    Parameters
    ----------
    params : BatchParams
    spacing : ndarray, shape (B,)
        Desired adjacent distance d (eq. 8); ``d_α = ‖d‖_σ``, ``r = κ d``,
        ``r_α = ‖r‖_σ`` (text below eq. 7).
    d_L : ndarray, shape (B,)
        Desired leader distance; ``d_αL = ‖d_L‖_σ`` with ε_L.
    law : LawOptions
        ``alpha_sigmoid`` sets the α sigmoid's divisor (1, or d for the
        authors); ``leader_sigmoid`` the leader slope ``a_σL / d_αL`` (paper)
        or ``1 / d_L`` (authors).
    """
    r = interaction_range(spacing, params.kappa)
    authors_leader = law.leader_sigmoid == "authors"
    d_alpha_L = sigma_norm_scalar(d_L, params.eps_L)
    cols = {
        I_EPS: params.eps,
        I_D_ALPHA: sigma_norm_scalar(spacing, params.eps),
        I_R_ALPHA: sigma_norm_scalar(r, params.eps),
        I_R_SQ: r * r * _CUTOFF_SLACK,
        I_A: params.a,
        I_B: params.b,
        I_H: params.h,
        I_C1A: params.c1_alpha,
        I_C2A: params.c2_alpha,
        I_C_OFF: sigmoid_offset(params.a, params.b),
        I_EPS_L: params.eps_L,
        I_D_ALPHA_L: d_alpha_L,
        I_A_L: params.a_L,
        I_B_L: params.b_L,
        I_A_SIGMA_L: 1.0 if authors_leader else params.a_sigma_L,
        I_C_L: sigmoid_offset(params.a_L, params.b_L),
        I_C1G: params.c1_gamma,
        I_C2G: params.c2_gamma,
        I_INV_EPS: 1.0 / params.eps,
        I_INV_R_ALPHA: 1.0 / sigma_norm_scalar(r, params.eps),
        I_INV_1MH: 1.0 / (1.0 - params.h),
        I_R_CUT: r * np.sqrt(_CUTOFF_SLACK),
        I_ALPHA_W: spacing if law.alpha_sigmoid == "authors" else 1.0,
        I_L_DIV: d_L if authors_leader else d_alpha_L,
        I_C2G_T: -1.0 if law.c2_gamma_tangential is None else law.c2_gamma_tangential,
        I_REP_G: spacing / np.sqrt(1.0 + params.eps * spacing * spacing) if law.alpha_unit_repulsion else -1.0,
        I_INV_ALPHA_W: 1.0 / spacing if law.alpha_sigmoid == "authors" else 1.0,
        I_HOLE_C: law.hole_filling,
        I_D_L: d_L,
        I_R: r,
    }
    out = np.empty((params.batch_size, N_COEFFS))
    for k, v in cols.items():
        out[:, k] = v
    return out


@njit(**_JIT)
def alpha_constants(c):
    """The α law's scalars of one member as a tuple (kept in registers by the pair loops)."""
    return (
        c[I_EPS],
        c[I_INV_EPS],
        c[I_INV_R_ALPHA],
        c[I_H],
        c[I_INV_1MH],
        c[I_D_ALPHA],
        c[I_C_OFF],
        c[I_A] + c[I_B],
        c[I_A] - c[I_B],
        c[I_C1A],
        c[I_C2A],
        c[I_INV_ALPHA_W],
        c[I_REP_G],
    )


# Taylor coefficients (−1)^m / (2m + 1)! of sin, m = 0..9, for :func:`ramp_bump`.
_S0, _S1, _S2, _S3, _S4 = 1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S5, _S6, _S7, _S8, _S9 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0, 1.0 / 355687428096000.0, -1.0 / 121645100408832000.0


@njit(**_JIT)
def ramp_bump(y):
    """The ramp of ρ_h (eq. 6), ``½[1 + cos(π y)]`` for ``y = (x − h)/(1 − h)`` in [0, 1], without a libm call.

    With ``θ = π (y − ½)`` in [−π/2, π/2], ``cos(π y) = −sin θ``, and ``sin θ``
    is its Taylor polynomial to ``θ¹⁹``, evaluated in powers of ``θ²`` (two
    independent Horner chains). The truncation error is below
    ``(π/2)²¹ / 21! < 3e-16``; ``tests/terms/test_cells.py`` checks the result against
    ``numpy.cos`` to 1e-15.
    """
    t = math.pi * (y - 0.5)
    u = t * t
    u2 = u * u
    even = _S0 + u2 * (_S2 + u2 * (_S4 + u2 * (_S6 + u2 * _S8)))
    odd = _S1 + u2 * (_S3 + u2 * (_S5 + u2 * (_S7 + u2 * _S9)))
    return 0.5 - 0.5 * t * (even + u * odd)


@njit(**_JIT)
def alpha_pair(sq, k):
    """Coefficients ``(c_q, c_p)`` of the α law for one pair at squared distance ``sq``.

    ``s = sqrt(1 + ε sq)``, ``z = (s − 1)/ε = ‖q_j − q_i‖_σ`` (eq. 5),
    ``a_ij = ρ_h(z / r_α)`` (eqs. 5–6) and
    ``φ((z − d_α)/w) = ½[(a+b) σ1((z − d_α)/w + c) + (a − b)]`` (eq. 5; ``w = 1``
    as printed, ``w = d`` for the authors' ``model.alpha_sigmoid``);
    ``c_q = c1α a_ij φ / s`` (so ``c_q (q_j − q_i) = c1α φ_α(z) n_ij``)
    and ``c_p = c2α a_ij``. Both are 0 beyond ``z > r_α`` (eq. 6).
    With ``t = sqrt(1 + w²)``, ``φ / s = ½ ((a+b) w + (a−b) t) / (s t)``: one division.
    The robust law (``rep_g > 0``) replaces a repulsive ``φ / s`` by
    ``φ · rep_g / ‖q_j − q_i‖`` (repulsion along the unit vector).

    Parameters
    ----------
    sq : float
    k : tuple, from :func:`alpha_constants`
    """
    eps, inv_eps, inv_r_alpha, h, inv_1mh, d_alpha, c_off, apb, amb, c1, c2, inv_w, rep_g = k
    s = math.sqrt(1.0 + eps * sq)
    z = (s - 1.0) * inv_eps
    x = z * inv_r_alpha
    if x > 1.0:
        return 0.0, 0.0
    if x < h:  # ρ_h, eq. 6
        bump = 1.0
    else:
        bump = ramp_bump((x - h) * inv_1mh)
    w = (z - d_alpha) * inv_w + c_off  # w = 1 as printed in eq. 5, w = d for the authors' law
    t = math.sqrt(1.0 + w * w)
    num = apb * w + amb * t  # 2 t φ
    if num < 0.0 and rep_g > 0.0:  # robust law: unit-vector repulsion (control.alpha_law)
        return (c1 * bump * 0.5) * num * rep_g / (t * math.sqrt(max(sq, 1e-300))), c2 * bump
    return (c1 * bump * 0.5) * num / (s * t), c2 * bump


@njit(**_JIT)
def alpha_member(q, p, sensed, c, out):
    """Add the α term of eq. 4 for one member to ``out``, testing every pair.

    ``u_i += Σ_j c1α φ_α(z_ij) n_ij + c2α a_ij (p_j − p_i)`` over sensed pairs
    within ``r`` (eq. 1), with the coefficients of :func:`alpha_pair`. The pair
    term is antisymmetric, so each unordered pair is evaluated once.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    sensed : ndarray of bool, shape (N,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    """
    n, dim = q.shape
    r_sq = c[I_R_SQ]
    k = alpha_constants(c)
    for i in range(n):
        if not sensed[i]:
            continue
        for j in range(i + 1, n):
            if not sensed[j]:
                continue
            sq = 0.0
            for d in range(dim):
                dq = q[j, d] - q[i, d]
                sq += dq * dq
            if sq >= r_sq:
                continue
            c_q, c_p = alpha_pair(sq, k)
            for d in range(dim):
                f = c_q * (q[j, d] - q[i, d]) + c_p * (p[j, d] - p[i, d])
                out[i, d] += f
                out[j, d] -= f


#: Candidates per block of :func:`_cell_rows`: in-range pairs are collected
#: into blocks of this size before their coefficients are computed.
PAIR_BLOCK = 256


@njit(**_JIT)
def pair_coefficients(sqb, m, k, cq, cp):
    """:func:`alpha_pair` for ``m`` squared distances at once: ``cq[j], cp[j]`` of ``sqb[j]``, ``j < m``.

    The same arithmetic as :func:`alpha_pair` (eqs. 5–6), written without
    branches inside the loop (the pieces of ρ_h and the robust repulsion are
    selects), so that the compiler can evaluate several pairs per SIMD
    instruction; every result equals :func:`alpha_pair`'s bit for bit.

    Parameters
    ----------
    sqb : ndarray, shape (>= m,)
        Squared distances, each below the pre-test range ``r²``.
    m : int
    k : tuple, from :func:`alpha_constants`
    cq, cp : ndarray, shape (>= m,), first m entries overwritten
    """
    eps, inv_eps, inv_r_alpha, h, inv_1mh, d_alpha, c_off, apb, amb, c1, c2, inv_w, rep_g = k
    if rep_g > 0.0:  # robust law: unit-vector repulsion where φ < 0
        for j in range(m):
            sq = sqb[j]
            s = math.sqrt(1.0 + eps * sq)
            z = (s - 1.0) * inv_eps
            x = z * inv_r_alpha
            ramp = ramp_bump((x - h) * inv_1mh)
            bump = 1.0 if x < h else ramp  # ρ_h, eq. 6
            bump = 0.0 if x > 1.0 else bump
            w = (z - d_alpha) * inv_w + c_off
            t = math.sqrt(1.0 + w * w)
            num = apb * w + amb * t
            attract = (c1 * bump * 0.5) * num / (s * t)
            repel = (c1 * bump * 0.5) * num * rep_g / (t * math.sqrt(max(sq, 1e-300)))
            cq[j] = repel if num < 0.0 else attract
            cp[j] = c2 * bump
    else:
        for j in range(m):
            sq = sqb[j]
            s = math.sqrt(1.0 + eps * sq)
            z = (s - 1.0) * inv_eps
            x = z * inv_r_alpha
            ramp = ramp_bump((x - h) * inv_1mh)
            bump = 1.0 if x < h else ramp  # ρ_h, eq. 6
            bump = 0.0 if x > 1.0 else bump
            w = (z - d_alpha) * inv_w + c_off  # eq. 5 (w = d for the authors' law)
            t = math.sqrt(1.0 + w * w)
            num = apb * w + amb * t  # 2 t φ
            cq[j] = (c1 * bump * 0.5) * num / (s * t)
            cp[j] = c2 * bump


@njit(**_JIT)
def _flush_pairs(qs, ps, ia, ib, sqb, m, k, cq, cp, own, spill):
    """Evaluate the ``m`` collected pairs ``(ia[j], ib[j])`` and add them up, in order (eq. 4).

    ``f = c_q (q_b − q_a) + c_p (p_b − p_a)`` with the coefficients of
    :func:`pair_coefficients` (one vectorised pass over the block);
    ``own[a] += f``, ``spill[b] −= f``.
    """
    dim = qs.shape[1]
    pair_coefficients(sqb, m, k, cq, cp)
    for j in range(m):
        a = ia[j]
        b = ib[j]
        f0 = cq[j] * (qs[b, 0] - qs[a, 0]) + cp[j] * (ps[b, 0] - ps[a, 0])
        f1 = cq[j] * (qs[b, 1] - qs[a, 1]) + cp[j] * (ps[b, 1] - ps[a, 1])
        own[a, 0] += f0
        own[a, 1] += f1
        spill[b, 0] -= f0
        spill[b, 1] -= f1
        if dim == 3:
            f2 = cq[j] * (qs[b, 2] - qs[a, 2]) + cp[j] * (ps[b, 2] - ps[a, 2])
            own[a, 2] += f2
            spill[b, 2] -= f2


@njit(**_JIT)
def _collect_candidates(q, a, qa0, qa1, qa2, b0, b1, r_sq, ia, ib, sqb, m):
    """Append the candidates ``b0 .. b1 − 1`` of agent ``a`` (at ``(qa0, qa1, qa2)``) that lie within the pre-test range to the block.

    Branch-free: every candidate is written at slot ``m`` and ``m`` advances
    only for ``‖q_b − q_a‖² < r_sq``. Returns the new ``m``.
    """
    dim = q.shape[1]
    for bb in range(b0, b1):
        d0 = q[bb, 0] - qa0
        d1 = q[bb, 1] - qa1
        sq = d0 * d0 + d1 * d1
        if dim == 3:
            d2 = q[bb, 2] - qa2
            sq += d2 * d2
        ia[m] = a
        ib[m] = bb
        sqb[m] = sq
        m += sq < r_sq
    return m


@njit(**_JIT)
def _cell_rows(qs, ps, coords, starts, dims, hashed, c, a0, a1, own, spill):
    """α sums of the cell-sorted agents ``a0 .. a1 − 1``, each pair evaluated once (half shell).

    Agent ``a`` takes the candidates ``b > a`` of the slices of
    :func:`flockform.terms.cells.neighbour_slices` (its own and the adjacent
    cells; on a dense grid a row of three x-adjacent cells is one contiguous
    slice of the sorted arrays) within the pre-test range ``r``. The pair term
    ``f_ab = c_q (q_b − q_a) + c_p (p_b − p_a)`` (eq. 4) is antisymmetric, so
    ``own[a]`` is overwritten with ``Σ_{b > a} f_ab`` and ``−f_ab`` is added
    to ``spill[b]``: the α acceleration of row ``a`` is ``own[a]`` plus the
    spill arrays of every slice of agents that starts at or before ``a``.

    The pairs are handled in blocks of :data:`PAIR_BLOCK` in-range candidates
    (from one or several agents): a branch-free pass collects them (the two
    rows and the squared distance), :func:`pair_coefficients` evaluates their
    coefficients in one vectorised pass, and :func:`_flush_pairs` adds the pair
    terms in candidate order.

    Parameters
    ----------
    qs, ps : ndarray, shape (M, D)
        Positions and velocities of the sensed agents in slot order.
    coords, starts, dims, hashed
        From :func:`flockform.terms.cells.build_cells`.
    c : ndarray, shape (N_COEFFS,)
    a0, a1 : int
    own : ndarray, shape (M, D), rows a0..a1−1 overwritten
    spill : ndarray, shape (M, D), rows > a0 updated (the caller zeroes them)

    Returns
    -------
    int
        ``reach``: every row of ``spill`` this call updated lies below it.
    """
    dim = qs.shape[1]
    r_sq = c[I_R_SQ]
    k = alpha_constants(c)
    reach = a0
    ia = np.empty(PAIR_BLOCK + 1, dtype=np.int64)
    ib = np.empty(PAIR_BLOCK + 1, dtype=np.int64)
    sqb = np.empty(PAIR_BLOCK + 1)
    cq = np.empty(PAIR_BLOCK + 1)
    cp = np.empty(PAIR_BLOCK + 1)
    lo_s = np.empty(27, dtype=np.int64)
    hi_s = np.empty(27, dtype=np.int64)
    own[a0:a1] = 0.0
    n_s = 0
    px, py, pz = -1, -1, -1
    m = 0
    for a in range(a0, a1):
        cx, cy, cz = coords[a, 0], coords[a, 1], coords[a, 2]
        if cx != px or cy != py or cz != pz or a == a0:  # slices are shared by the agents of one cell
            n_s = neighbour_slices(cx, cy, cz, dim, starts, dims, hashed, lo_s, hi_s)
            px, py, pz = cx, cy, cz
            for s in range(n_s):
                reach = max(reach, hi_s[s])
        qa0 = qs[a, 0]
        qa1 = qs[a, 1]
        qa2 = qs[a, 2] if dim == 3 else 0.0
        for s in range(n_s):
            b = max(lo_s[s], a + 1)
            b1 = hi_s[s]
            while b < b1:
                stop = min(b1, b + PAIR_BLOCK - m)
                m = _collect_candidates(qs, a, qa0, qa1, qa2, b, stop, r_sq, ia, ib, sqb, m)
                b = stop
                if m == PAIR_BLOCK:
                    _flush_pairs(qs, ps, ia, ib, sqb, m, k, cq, cp, own, spill)
                    m = 0
    _flush_pairs(qs, ps, ia, ib, sqb, m, k, cq, cp, own, spill)
    return reach


#: Default skin of the pair list of :func:`alpha_member_listed`, as a fraction of the range ``r``.
VERLET_SKIN = 0.5

#: Capacity of that pair list: at most ``max(VERLET_MIN_CAPACITY, VERLET_PER_AGENT · N)`` pairs
#: (and never more than every pair); a step whose list would hold more scans every pair.
VERLET_MIN_CAPACITY = 4096
VERLET_PER_AGENT = 64


#: Below this many listed pairs per agent, :func:`_listed_sums` adds each pair's term to
#: ``out[i]`` in place; from it on, it keeps row i's sum in registers over its run of pairs.
SHORT_ROWS = 4

#: The rebuild scan of :func:`alpha_member_listed` runs over rows padded to a multiple of this
#: many agents, so that its loop is one vectorised body with no scalar remainder.
SCAN_LANES = 16

#: Bits of each 64-agent word that the scan reads without a branch (rows of the formed rings hold
#: one or two listed pairs); the rest are read in a loop.
SCAN_UNROLL = 2


@njit(**_JIT)
def _padded(n):
    """``n`` rounded up to a multiple of :data:`SCAN_LANES`."""
    return (n + SCAN_LANES - 1) // SCAN_LANES * SCAN_LANES


@njit(**_JIT)
def _scan_pairs(q, list_sq, soa, li, lj, cap):
    """Write every pair ``(i, j > i)`` with ``‖q_j − q_i‖² < list_sq`` to ``li, lj`` in that order; return their number.

    The squared distance is that of :func:`alpha_member`'s test, term by term
    (``d0² + d1² (+ d2²)``, ``d = q_j − q_i``). Each row i is tested against
    every agent at once, 64 at a time: the loop over j has no branch and no
    data-dependent store (the compiler evaluates several j per SIMD
    instruction) and sets bit ``j`` of a 64-bit word where ``j > i``,
    ``j < n`` and the pair is within range (from the block of
    :data:`SCAN_LANES` agents that holds ``i + 1`` on); the set bits are then read in
    ascending order (:func:`_trailing_zeros`). The first :data:`SCAN_UNROLL`
    reads of each word have no branch: when a word has fewer set bits, the
    extra write lands past the end of the list, in a slot that stays unused or
    is taken by a later pair. Pairs past ``cap`` are counted but not written
    (the caller tests every pair instead).

    Parameters
    ----------
    q : ndarray, shape (N, D), finite
    list_sq : float
    soa : ndarray, shape (3, >= N rounded up to SCAN_LANES), zero beyond N; rows 0..D−1 overwritten
    li, lj : ndarray of int, shape (cap + 1,)
    cap : int
    """
    n, dim = q.shape
    n_pad = _padded(n)
    for i in range(n):
        for d in range(dim):
            soa[d, i] = q[i, d]
    x = soa[0]
    y = soa[1]
    z = soa[2]
    nl = 0
    for i in range(n):
        xi = x[i]
        yi = y[i]
        zi = z[i]
        j0 = (i + 1) // SCAN_LANES * SCAN_LANES  # the lanes from the one holding i + 1 on: whole vector bodies
        for w0 in range(j0 // 64 * 64, n_pad, 64):
            word = np.uint64(0)
            if dim == 2:
                for j in range(max(w0, j0), min(n_pad, w0 + 64)):
                    d0 = x[j] - xi
                    d1 = y[j] - yi
                    keep = (d0 * d0 + d1 * d1 < list_sq) & (j > i) & (j < n)
                    word |= np.uint64(keep) << np.uint64(j - w0)
            else:
                for j in range(max(w0, j0), min(n_pad, w0 + 64)):
                    d0 = x[j] - xi
                    d1 = y[j] - yi
                    d2 = z[j] - zi
                    keep = (d0 * d0 + d1 * d1 + d2 * d2 < list_sq) & (j > i) & (j < n)
                    word |= np.uint64(keep) << np.uint64(j - w0)
            for _ in range(SCAN_UNROLL):  # the first bits without a branch; on an empty word the write lands past the list's end
                t = min(nl, cap)
                li[t] = i
                lj[t] = w0 + _trailing_zeros(word)
                nl += word != 0
                word &= word - np.uint64(1)
            while word != 0:
                t = min(nl, cap)
                li[t] = i
                lj[t] = w0 + _trailing_zeros(word)
                nl += 1
                word &= word - np.uint64(1)
    return nl


@njit(**_JIT)
def verlet_work(n, dim):
    """Work arrays of :func:`alpha_member_listed` for one member of ``n`` agents in ``dim`` dimensions.

    Returns
    -------
    tuple
        ``(li, lj, ref, info, ia, ib, sqb, cq, cp, dqb, soa)``: the listed pairs ``(li[t], lj[t])``
        (shape (capacity + 1,)), the positions the list was built on (shape (n, dim)),
        ``info = [list length, valid]``, the pair block of :data:`PAIR_BLOCK` entries
        (``dqb``, shape (3, PAIR_BLOCK + 1): the blocks' ``q_j − q_i``) and the positions
        by coordinate for the rebuild's scan (``soa``, shape (3, n rounded up to a multiple
        of :data:`SCAN_LANES`), zero beyond n).
        ``info[1] = 0`` (no valid list): the first call builds it.
    """
    cap = min(n * (n - 1) // 2, max(VERLET_MIN_CAPACITY, VERLET_PER_AGENT * n))
    li = np.empty(cap + 1, dtype=np.int64)
    lj = np.empty(cap + 1, dtype=np.int64)
    ref = np.empty((n, dim))
    info = np.zeros(2, dtype=np.int64)
    ia = np.empty(PAIR_BLOCK + 1, dtype=np.int64)
    ib = np.empty(PAIR_BLOCK + 1, dtype=np.int64)
    sqb = np.empty(PAIR_BLOCK + 1)
    cq = np.empty(PAIR_BLOCK + 1)
    cp = np.empty(PAIR_BLOCK + 1)
    dqb = np.empty((3, PAIR_BLOCK + 1))
    soa = np.zeros((3, _padded(n)))
    return li, lj, ref, info, ia, ib, sqb, cq, cp, dqb, soa


@njit(inline="always", **_JIT)
def _listed_sums(q, p, li, lj, nl, k, sqb, cq, cp, dqb, out):
    """Add the α pair terms of the listed pairs ``(li[t], lj[t])``, ``t < nl``, to ``out`` (eq. 4).

    The list is in the order ``(i, j > i)`` of :func:`alpha_member`. Per block
    of :data:`PAIR_BLOCK` listed pairs: one pass gathers ``q_j − q_i`` and the
    squared distances, :func:`pair_coefficients` evaluates the block (a pair
    beyond ``r`` gets ``c_q = c_p = 0`` from ρ_h, eq. 6, so its term is a
    zero), and one pass adds ``f = c_q (q_j − q_i) + c_p (p_j − p_i)`` to
    ``out[i]`` and ``−f`` to ``out[j]``. With at least :data:`SHORT_ROWS`
    listed pairs per agent, ``out[i]`` is summed in registers over its run of
    pairs; with fewer (rows of one or two pairs, where the test for a new row
    would mispredict), each term is added to ``out[i]`` in place. Either way
    no pair of row i touches ``out[i]`` otherwise, so every sum is
    :func:`alpha_member`'s, term by term in the same order (a zero term can
    only turn a −0.0 into +0.0).
    """
    dim = q.shape[1]
    if nl == 0:
        return
    # Rows of a few pairs (the formed rings of the optimisers: about one per agent) add in place;
    # longer rows keep row i's sum in registers. Both add the same terms in the same order.
    short_rows = nl < SHORT_ROWS * q.shape[0]
    a = li[0]
    acc0 = out[a, 0]
    acc1 = out[a, 1]
    acc2 = out[a, 2] if dim == 3 else 0.0
    for t0 in range(0, nl, PAIR_BLOCK):
        m = min(nl, t0 + PAIR_BLOCK) - t0
        if dim == 2:  # gather (vectorisable: one loop per dimension count)
            for x in range(m):
                i = li[t0 + x]
                j = lj[t0 + x]
                d0 = q[j, 0] - q[i, 0]
                d1 = q[j, 1] - q[i, 1]
                dqb[0, x] = d0
                dqb[1, x] = d1
                sqb[x] = d0 * d0 + d1 * d1
        else:
            for x in range(m):
                i = li[t0 + x]
                j = lj[t0 + x]
                d0 = q[j, 0] - q[i, 0]
                d1 = q[j, 1] - q[i, 1]
                d2 = q[j, 2] - q[i, 2]
                dqb[0, x] = d0
                dqb[1, x] = d1
                dqb[2, x] = d2
                sqb[x] = d0 * d0 + d1 * d1 + d2 * d2
        pair_coefficients(sqb, m, k, cq, cp)
        if short_rows:  # add up, in list order, in place: no branch on the row
            if dim == 2:
                for x in range(m):
                    i = li[t0 + x]
                    j = lj[t0 + x]
                    f0 = cq[x] * dqb[0, x] + cp[x] * (p[j, 0] - p[i, 0])
                    f1 = cq[x] * dqb[1, x] + cp[x] * (p[j, 1] - p[i, 1])
                    out[i, 0] += f0
                    out[i, 1] += f1
                    out[j, 0] -= f0
                    out[j, 1] -= f1
            else:
                for x in range(m):
                    i = li[t0 + x]
                    j = lj[t0 + x]
                    f0 = cq[x] * dqb[0, x] + cp[x] * (p[j, 0] - p[i, 0])
                    f1 = cq[x] * dqb[1, x] + cp[x] * (p[j, 1] - p[i, 1])
                    f2 = cq[x] * dqb[2, x] + cp[x] * (p[j, 2] - p[i, 2])
                    out[i, 0] += f0
                    out[i, 1] += f1
                    out[i, 2] += f2
                    out[j, 0] -= f0
                    out[j, 1] -= f1
                    out[j, 2] -= f2
        elif dim == 2:  # add up, in list order
            for x in range(m):
                i = li[t0 + x]
                j = lj[t0 + x]
                if i != a:
                    out[a, 0] = acc0
                    out[a, 1] = acc1
                    a = i
                    acc0 = out[a, 0]
                    acc1 = out[a, 1]
                f0 = cq[x] * dqb[0, x] + cp[x] * (p[j, 0] - p[i, 0])
                f1 = cq[x] * dqb[1, x] + cp[x] * (p[j, 1] - p[i, 1])
                acc0 += f0
                acc1 += f1
                out[j, 0] -= f0
                out[j, 1] -= f1
        else:
            for x in range(m):
                i = li[t0 + x]
                j = lj[t0 + x]
                if i != a:
                    out[a, 0] = acc0
                    out[a, 1] = acc1
                    out[a, 2] = acc2
                    a = i
                    acc0 = out[a, 0]
                    acc1 = out[a, 1]
                    acc2 = out[a, 2]
                f0 = cq[x] * dqb[0, x] + cp[x] * (p[j, 0] - p[i, 0])
                f1 = cq[x] * dqb[1, x] + cp[x] * (p[j, 1] - p[i, 1])
                f2 = cq[x] * dqb[2, x] + cp[x] * (p[j, 2] - p[i, 2])
                acc0 += f0
                acc1 += f1
                acc2 += f2
                out[j, 0] -= f0
                out[j, 1] -= f1
                out[j, 2] -= f2
    if short_rows:
        return
    out[a, 0] = acc0
    out[a, 1] = acc1
    if dim == 3:
        out[a, 2] = acc2


@njit(**_JIT)
def alpha_member_listed(q, p, c, out, skin, work):
    """Add the α term of eq. 4 for one member (every agent sensed) to ``out``, as :func:`alpha_member`.

    The same sums, bit for bit, found faster:

    * the listed pairs are evaluated in blocks by :func:`_listed_sums`
      (:func:`pair_coefficients`, vectorised and bit-identical to
      :func:`alpha_pair`; a listed pair beyond ``r`` adds a zero) and added
      in the order ``(i, j > i)`` of :func:`alpha_member`; without a list
      (overflow) every pair is tested branch-free and the in-range ones are
      evaluated the same way;
    * with ``skin > 0`` a *Verlet list* of the pairs within ``r + s``
      (``s = skin · r``) is kept in ``work``; while no agent has moved more than
      ``s / 2`` since it was built, every pair within ``r`` is in it (a pair's
      distance changes by at most the two displacements), so only the listed
      pairs are tested (precisely: while the two largest displacements sum to less
      than ``s``). Otherwise (or when the list would exceed its capacity)
      every pair is tested and the list rebuilt. ``skin = 0`` tests every pair
      at every step.

    A non-finite position makes the call fall back to :func:`alpha_member`
    (NaN/inf spread as in the reference) and drop the list.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    skin : float
        Skin as a fraction of ``r`` (>= 0).
    work : tuple
        From :func:`verlet_work` (``n, dim`` of ``q``), kept between the steps of one member.
    """
    n, dim = q.shape
    li, lj, ref, info, ia, ib, sqb, cq, cp, dqb, soa = work
    r_sq = c[I_R_SQ]
    k = alpha_constants(c)
    cap = li.shape[0] - 1
    s = skin * math.sqrt(r_sq)
    rebuild = True
    if skin > 0.0 and info[1] == 1:
        # A pair's distance changed by at most the sum of its two displacements, so the
        # list holds every pair within r while the two largest displacements sum to < s.
        first = 0.0
        second = 0.0
        finite = True
        for i in range(n):
            dd = 0.0
            for d in range(dim):
                e = q[i, d] - ref[i, d]
                dd += e * e
            finite &= dd < math.inf  # False for inf and NaN
            second = max(second, min(first, dd))  # the two largest so far, without a branch
            first = max(first, dd)
        rebuild = not (finite and math.sqrt(first) + math.sqrt(second) <= s * (1.0 - 1e-9))
    listed = not rebuild
    if rebuild:
        nan_if_not_finite = 0.0  # x · 0 is NaN for x = ±inf or NaN, else ±0 (no branch)
        for i in range(n):
            for d in range(dim):
                nan_if_not_finite += q[i, d] * 0.0
        if not nan_if_not_finite == 0.0:
            info[1] = 0
            alpha_member(q, p, np.ones(n, dtype=np.bool_), c, out)
            return
        list_sq = (math.sqrt(r_sq) + s) ** 2 * (1.0 + 1e-9)
        # rebuild the list: every pair within r + s, in the order (i, j > i)
        nl = _scan_pairs(q, list_sq, soa, li, lj, cap)
        listed = nl <= cap
        info[0] = nl
        info[1] = 1 if (skin > 0.0 and listed) else 0
        if info[1] == 1:
            for i in range(n):
                for d in range(dim):
                    ref[i, d] = q[i, d]
    if listed:
        _listed_sums(q, p, li, lj, info[0], k, sqb, cq, cp, dqb, out)
        return
    m = 0  # the list would exceed its capacity: test every pair
    for i in range(n):
        qi0 = q[i, 0]
        qi1 = q[i, 1]
        qi2 = q[i, 2] if dim == 3 else 0.0
        j = i + 1
        while j < n:
            stop = min(n, j + PAIR_BLOCK - m)
            m = _collect_candidates(q, i, qi0, qi1, qi2, j, stop, r_sq, ia, ib, sqb, m)
            j = stop
            if m == PAIR_BLOCK:
                _flush_pairs(q, p, ia, ib, sqb, m, k, cq, cp, out, out)
                m = 0
    _flush_pairs(q, p, ia, ib, sqb, m, k, cq, cp, out, out)


@njit(**_JIT)
def alpha_cells(q, p, sensed, c, out, max_cells):
    """Add the α term of eq. 4 for one member to ``out``, pairs from a cell list, one thread.

    Same sums as :func:`alpha_member`; falls back to it when a position is not
    finite (so NaN/inf propagate as in the dense reference).

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    sensed : ndarray of bool, shape (N,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    max_cells : int
        Largest dense grid of :func:`flockform.terms.cells.build_cells`.
    """
    ok, order, cell_s, starts, dims, coords, hashed = build_cells(q, sensed, c[I_R_CUT], max_cells)
    if not ok:
        alpha_member(q, p, sensed, c, out)
        return
    m = order.shape[0]
    dim = q.shape[1]
    qs = np.empty((m, dim))
    ps = np.empty((m, dim))
    for a in range(m):
        for d in range(dim):
            qs[a, d] = q[order[a], d]
            ps[a, d] = p[order[a], d]
    own = np.empty((m, dim))
    spill = np.zeros((m, dim))
    _cell_rows(qs, ps, coords, starts, dims, hashed, c, 0, m, own, spill)
    for a in range(m):
        for d in range(dim):
            out[order[a], d] += own[a, d] + spill[a, d]


@njit(cache=JIT_CACHE, error_model="numpy", parallel=True)
def alpha_cells_parallel(q, p, sensed, c, out, max_cells, n_slices):
    """:func:`alpha_cells` with the agents spread over numba's threads (``prange``).

    The sorted agents are cut into ``n_slices`` contiguous slices, each with
    its own spill array (:func:`_cell_rows`); the sums then depend on
    ``n_slices`` (round-off only) but not on the number of threads.

    Parameters
    ----------
    q, p, sensed, c, out, max_cells
        As in :func:`alpha_cells`.
    n_slices : int
        See :func:`flockform.terms.alpha_numba.spill_slices`.
    """
    ok, order, cell_s, starts, dims, coords, hashed = build_cells(q, sensed, c[I_R_CUT], max_cells)
    if not ok:
        alpha_member(q, p, sensed, c, out)
        return
    m = order.shape[0]
    dim = q.shape[1]
    qs = np.empty((m, dim))
    ps = np.empty((m, dim))
    for a in prange(m):
        for d in range(dim):
            qs[a, d] = q[order[a], d]
            ps[a, d] = p[order[a], d]
    own = np.empty((m, dim))
    spill = np.empty((n_slices, m, dim))
    width = (m + n_slices - 1) // n_slices
    for t in prange(n_slices):
        a0 = min(m, t * width)
        spill[t, a0:] = 0.0
        _cell_rows(qs, ps, coords, starts, dims, hashed, c, a0, min(m, a0 + width), own, spill[t])
    for a in prange(m):
        last = min(n_slices - 1, a // width)
        for d in range(dim):
            acc = own[a, d]
            for t in range(last + 1):
                acc += spill[t, a, d]
            out[order[a], d] += acc


@njit(**_JIT)
def gamma_member(q, p, q_r, p_r, c, out):
    """Add the γ term of eq. 4 for one member to ``out``.

    ``u_i += −c1γ φ_αL(‖q_i − q_r‖_σ) n_{i,r} − c2γ (p_i − p_r)`` with the σ-norm
    in ε_L, ``n_{i,r} = (q_i − q_r)/sqrt(1 + ε_L‖q_i − q_r‖²)`` (reading 1, docs/readings.md) and
    the single-circle ``φ_αL(z) = φ_L(z − d_αL)`` (eq. 5, Assumptions 1–2), whose
    sigmoid argument is ``slope (z − d_αL)/div + c_L`` with ``slope/div`` equal to
    ``a_σL/d_αL`` (Assumption 2) or the authors' ``1/d_L``.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    q_r, p_r : ndarray, shape (D,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    """
    gamma_rows(q, p, q_r, p_r, c, out, 0, q.shape[0])


@njit(**_JIT)
def gamma_rows(q, p, q_r, p_r, c, out, i0, i1):
    """Add the γ term of eq. 4 of agents ``i0 .. i1 − 1`` to ``out`` (see :func:`gamma_member` and :func:`gamma_rows_into`).

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    q_r, p_r : ndarray, shape (D,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), rows i0..i1−1 updated in place
    i0, i1 : int
    """
    gamma_rows_into(q, p, q_r, p_r, c, out, i0, i1, np.empty(i1 - i0))


@njit(**_JIT)
def gamma_rows_into(q, p, q_r, p_r, c, out, i0, i1, g):
    """Add the γ term of eq. 4 of agents ``i0 .. i1 − 1`` to ``out`` (see :func:`gamma_member`).

    The member's scalars are read once and the loop over agents has no
    branch inside (the damping variant is chosen outside it), so the
    compiler evaluates several agents per SIMD instruction.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    q_r, p_r : ndarray, shape (D,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), rows i0..i1−1 updated in place
    i0, i1 : int
    g : ndarray, shape (>= i1 − i0,)
        Scratch space (overwritten), so that a caller looping over steps allocates it once.
    """
    dim = q.shape[1]
    eps_L = c[I_EPS_L]
    d_aL = c[I_D_ALPHA_L]
    a_sigma = c[I_A_SIGMA_L]
    l_div = c[I_L_DIV]
    c_l = c[I_C_L]
    apb = c[I_A_L] + c[I_B_L]
    amb = c[I_A_L] - c[I_B_L]
    c1 = c[I_C1G]
    c2 = c[I_C2G]
    c_t = c[I_C2G_T]
    qr0 = q_r[0]
    qr1 = q_r[1]
    qr2 = q_r[2] if dim == 3 else 0.0
    pr0 = p_r[0]
    pr1 = p_r[1]
    pr2 = p_r[2] if dim == 3 else 0.0
    tangential = c_t >= 0.0
    for i in range(i0, i1):  # squared leader distances, contiguous
        rel0 = q[i, 0] - qr0
        rel1 = q[i, 1] - qr1
        sq = rel0 * rel0 + rel1 * rel1
        if dim == 3:
            rel2 = q[i, 2] - qr2
            sq += rel2 * rel2
        g[i - i0] = sq
    for i in range(i1 - i0):  # the leader action's coefficient of each agent (branch-free, vectorised)
        s = math.sqrt(1.0 + eps_L * g[i])
        z = (s - 1.0) / eps_L  # ‖q_i − q_r‖_σ with ε_L (eq. 5)
        w = a_sigma * (z - d_aL) / l_div + c_l  # φ_L, slope a_σL/d_αL (Assumption 2) or 1/d_L
        action = 0.5 * (apb * (w / math.sqrt(1.0 + w * w)) + amb)
        g[i] = c1 * action / s
    if tangential:  # split damping: −c2γ v_rad − c_t v_tan (control.GammaTerm.tangential)
        for i in range(i0, i1):
            gi = g[i - i0]
            rel0 = q[i, 0] - qr0
            rel1 = q[i, 1] - qr1
            rel2 = q[i, 2] - qr2 if dim == 3 else 0.0
            v0 = p[i, 0] - pr0
            v1 = p[i, 1] - pr1
            v2 = p[i, 2] - pr2 if dim == 3 else 0.0
            sq = rel0 * rel0 + rel1 * rel1
            dot = rel0 * v0 + rel1 * v1
            if dim == 3:
                sq += rel2 * rel2
                dot += rel2 * v2
            w_rad = dot / (sq + _RADIAL_DELTA_SQ)
            out[i, 0] += -gi * rel0 - c2 * (w_rad * rel0) - c_t * (v0 - w_rad * rel0)
            out[i, 1] += -gi * rel1 - c2 * (w_rad * rel1) - c_t * (v1 - w_rad * rel1)
            if dim == 3:
                out[i, 2] += -gi * rel2 - c2 * (w_rad * rel2) - c_t * (v2 - w_rad * rel2)
    else:
        for i in range(i0, i1):
            gi = g[i - i0]
            out[i, 0] += -gi * (q[i, 0] - qr0) - c2 * (p[i, 0] - pr0)
            out[i, 1] += -gi * (q[i, 1] - qr1) - c2 * (p[i, 1] - pr1)
            if dim == 3:
                out[i, 2] += -gi * (q[i, 2] - qr2) - c2 * (p[i, 2] - pr2)
