"""Cell-list neighbour search, compiled with numba (2-D and 3-D).

The α term of eq. 4 sums only over neighbours within the Euclidean range
``r = κ d`` (eq. 1). A cell list finds them in ``O(N)`` per step instead of
testing all ``N (N − 1) / 2`` pairs:

1. the bounding box of the sensed agents is cut into a grid of cubic cells of
   side ``w = r`` (so every neighbour of an agent lies in its own cell or one
   of the ``3^D − 1`` cells around it); when the box is so large, relative to
   ``r``, that the grid would hold more than ``max_cells`` cells (a swarm
   spread far apart), the cells keep their side ``r`` and are *hashed* into
   about ``2 M`` buckets instead (spatial hashing): a bucket may hold several
   far-apart cells, whose agents the distance test rejects, so the search
   stays exact and the candidates per agent stay those of side-``r`` cells;
2. the sensed agents are sorted by slot (cell or bucket) with a counting sort:
   ``order`` lists agent indices slot by slot and ``starts[c] : starts[c + 1]``
   is the slice of slot ``c``; :func:`neighbour_slices` gives the slices that
   hold an agent's candidates.

Unsensed agents (failed, Assumption 3) are left out of the list, so they are
nobody's neighbour. :func:`build_cells` returns ``ok = False`` when a position
is not finite; callers then fall back to testing every pair, which gives the
same NaN/inf results as the dense reference.

:func:`neighbour_pairs` lists every pair once (for tests and metrics);
the force kernels in :mod:`flockform.terms.kernels` walk the cells directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..jitcache import JIT_CACHE

__all__ = ["build_cells", "build_cells_into", "cell_work", "closest_pair_sq", "closest_pair_sq_cells", "hashed_slots", "neighbour_pairs", "neighbour_slices", "default_max_cells", "cell_coords", "cell_hash"]


def default_max_cells(n: int) -> int:
    """Largest grid :func:`build_cells` may use for ``n`` agents: ``max(64, 2 n)``.

    Parameters
    ----------
    n : int
        N, the agents of the run.

    Returns
    -------
    int
        The most cells.
    """
    return max(64, 2 * int(n))


#: Largest grid extent per axis, in cells, before the cell side is doubled
#: (keeps every integer cell coordinate far inside int64).
_MAX_AXIS_CELLS = 2.0**40

# Odd multipliers of the cell hash (spatial hashing, Teschner et al. 2003).
_P1, _P2, _P3 = 73856093, 19349663, 83492791


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def cell_hash(x, y, z, mask):
    """Bucket of the cell with integer coordinates ``(x, y, z)`` in a table of ``mask + 1`` buckets (a power of two)."""
    h = (x * _P1) ^ (y * _P2) ^ (z * _P3)
    h ^= h >> 21
    return h & mask


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def hashed_slots(m):
    """Buckets of a hashed grid for ``m`` agents: the smallest power of two ``≥ max(64, 2 m)``."""
    n_slots = 64
    while n_slots < 2 * m:
        n_slots *= 2
    return n_slots


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def cell_work(n, max_cells):
    """Work arrays of :func:`build_cells_into` for up to ``n`` agents, allocated once per run.

    Returns
    -------
    tuple of ndarray
        ``(order, cell_of, sorted_cell, coords, xyz, counts, fill)``.
    """
    slots = max(max_cells, hashed_slots(n))
    return (
        np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        np.zeros((n, 3), dtype=np.int64),
        np.zeros((n, 3), dtype=np.int64),
        np.empty(slots + 1, dtype=np.int64),
        np.empty(slots, dtype=np.int64),
    )


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def build_cells(q, sensed, cutoff, max_cells):
    """Sort the sensed agents into cells of side ``cutoff`` (a dense grid or, when too sparse, hashed buckets).

    The bounding box of the sensed agents is cut into cubic cells of side
    ``w = cutoff``. When that grid has at most ``max_cells`` cells it is used
    as it is (slot ``c = x + dims[0] (y + dims[1] z)``); otherwise (a sparse,
    spread-out swarm) the cells are hashed into ``T`` buckets, ``T`` the
    smallest power of two ``≥ max(64, 2 M)``, with :func:`cell_hash`: a bucket
    may then hold several cells, which only adds candidates that the distance
    test rejects, so the search stays exact with cells of side ``cutoff``.

    Parameters
    ----------
    q : ndarray, shape (N, D), D in {2, 3}
    sensed : ndarray of bool, shape (N,)
    cutoff : float
        Interaction range ``r`` (> 0).
    max_cells : int
        Largest dense grid; beyond it the cells are hashed.

    Returns
    -------
    ok : bool
        False when a sensed position is not finite (nothing else is valid then).
    order : ndarray of int64, shape (M,)
        The M sensed agents, sorted by slot.
    cell_of : ndarray of int64, shape (M,)
        Slot (cell or bucket) of ``order[k]``.
    starts : ndarray of int64, shape (S + 1,)
        ``order[starts[c]:starts[c + 1]]`` are the agents of slot c.
    dims : ndarray of int64, shape (3,)
        Grid size per axis in cells of side ``w`` (1 on the unused third axis in 2-D).
    coords : ndarray of int64, shape (M, 3)
        Integer cell coordinates of ``order[k]`` (0 on the unused third axis).
    hashed : bool
        True when the slots are hashed buckets, False for the dense grid.
    """
    return build_cells_into(q, sensed, cutoff, max_cells, cell_work(q.shape[0], max_cells))


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def build_cells_into(q, sensed, cutoff, max_cells, work):
    """:func:`build_cells` writing into the arrays of :func:`cell_work` (no allocation per call).

    The returned arrays are views of ``work``, valid until its next use.
    """
    order_w, cell_w, sorted_w, coords_w, xyz, counts_w, fill_w = work
    n, dim = q.shape
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    m = 0
    finite = True
    for i in range(n):
        if sensed[i]:
            m += 1
            for k in range(dim):
                v = q[i, k]
                if not np.isfinite(v):
                    finite = False
                if v < lo[k]:
                    lo[k] = v
                if v > hi[k]:
                    hi[k] = v
    dims = np.ones(3, dtype=np.int64)
    order = order_w[:m]
    cell_of = cell_w[:m]
    coords = coords_w[:m]
    empty = counts_w[:2]
    if m == 0 or not finite or not (cutoff > 0.0 and np.isfinite(cutoff)):
        empty[:] = 0
        return m == 0, order, cell_of, empty, dims, coords, False
    width = cutoff
    while True:
        total = 1.0
        widest = 0.0
        for k in range(dim):
            cells_k = np.floor((hi[k] - lo[k]) / width) + 1.0
            total *= cells_k
            widest = max(widest, cells_k)
        if widest <= _MAX_AXIS_CELLS:
            break
        width *= 2.0
    inv_w = 1.0 / width
    for k in range(dim):
        dims[k] = np.int64(np.floor((hi[k] - lo[k]) * inv_w)) + 1
    hashed = total > max_cells
    n_slots = hashed_slots(m) if hashed else dims[0] * dims[1] * dims[2]
    mask = n_slots - 1
    counts = counts_w[: n_slots + 1]
    counts[:] = 0
    k_out = 0
    for i in range(n):
        if sensed[i]:
            for k in range(dim):
                ck = np.int64((q[i, k] - lo[k]) * inv_w)
                if ck >= dims[k]:  # round-off at the upper edge
                    ck = dims[k] - 1
                xyz[k_out, k] = ck
            if hashed:
                c = cell_hash(xyz[k_out, 0], xyz[k_out, 1], xyz[k_out, 2], mask)
            else:
                c = xyz[k_out, 0] + dims[0] * (xyz[k_out, 1] + dims[1] * xyz[k_out, 2])
            cell_of[k_out] = c
            counts[c + 1] += 1
            k_out += 1
    fill = fill_w[:n_slots]
    for c in range(n_slots):
        fill[c] = counts[c]
        counts[c + 1] += counts[c]
    sorted_cell = sorted_w[:m]
    k_out = 0
    for i in range(n):
        if sensed[i]:
            c = cell_of[k_out]
            f = fill[c]
            order[f] = i
            sorted_cell[f] = c
            for k in range(3):
                coords[f, k] = xyz[k_out, k]
            fill[c] += 1
            k_out += 1
    return True, order, sorted_cell, counts, dims, coords, hashed


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def neighbour_slices(cx, cy, cz, dim, starts, dims, hashed, lo_out, hi_out):
    """Slices ``[lo_out[s], hi_out[s])`` of the sorted agents that hold every neighbour of cell ``(cx, cy, cz)``.

    Dense grid: one slice per row of three x-adjacent cells (3 in 2-D, 9 in
    3-D). Hashed: one slice per distinct bucket of the ``3^D`` cells around
    (a bucket shared by two of them is listed once).

    Parameters
    ----------
    cx, cy, cz : int
    dim : int
    starts, dims, hashed
        From :func:`build_cells`.
    lo_out, hi_out : ndarray of int64, shape (>= 27,), overwritten

    Returns
    -------
    int
        The number of slices.
    """
    zr = 1 if dim == 3 else 0
    n_out = 0
    if not hashed:
        x_lo = cx - 1 if cx > 0 else cx
        x_hi = cx + 1 if cx + 1 < dims[0] else cx
        for oz in range(-zr, zr + 1):
            z = cz + oz
            if z < 0 or z >= dims[2]:
                continue
            for oy in range(-1, 2):
                y = cy + oy
                if y < 0 or y >= dims[1]:
                    continue
                row = dims[0] * (y + dims[1] * z)
                lo_out[n_out] = starts[row + x_lo]
                hi_out[n_out] = starts[row + x_hi + 1]
                n_out += 1
        return n_out
    mask = starts.shape[0] - 2
    for oz in range(-zr, zr + 1):
        z = cz + oz
        if z < 0 or z >= dims[2]:
            continue
        for oy in range(-1, 2):
            y = cy + oy
            if y < 0 or y >= dims[1]:
                continue
            for ox in range(-1, 2):
                x = cx + ox
                if x < 0 or x >= dims[0]:
                    continue
                c = cell_hash(x, y, z, mask)
                lo = starts[c]
                seen = False
                for t in range(n_out):
                    if lo_out[t] == lo:
                        seen = True
                if not seen and starts[c + 1] > lo:
                    lo_out[n_out] = lo
                    hi_out[n_out] = starts[c + 1]
                    n_out += 1
    return n_out


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def cell_coords(c, dims):
    """Grid coordinates ``(x, y, z)`` of cell index ``c``."""
    x = c % dims[0]
    rest = c // dims[0]
    return x, rest % dims[1], rest // dims[1]


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def closest_pair_sq_cells(q, sensed, cutoff, max_cells, work, slices):
    """Smallest squared distance between two sensed agents closer than ``cutoff``, from a cell list.

    Every candidate pair (agents in the same or adjacent cells of side
    ``cutoff``) is tested once, as in :func:`flockform.terms.kernels._cell_rows`
    (the candidates after it in slot order), with the arithmetic of an
    all-pairs scan (``Σ_k (q_jk − q_ik)²``; the sign of a difference does not
    change its square). When some pair is closer than ``cutoff`` it is
    among the candidates, so the result is the all-pairs minimum bit for bit.

    Parameters
    ----------
    q : ndarray, shape (N, D), D in {2, 3}
    sensed : ndarray of bool, shape (N,)
    cutoff : float
        Cell side (> 0).
    max_cells : int
    work : tuple of ndarray
        From :func:`cell_work` for N agents.
    slices : ndarray of int64, shape (2, >= 27)
        Scratch for :func:`neighbour_slices`.

    Returns
    -------
    float
        The smallest squared distance; ``-1.0`` when no pair is closer than
        ``cutoff``; NaN when a position or ``cutoff`` is not finite.
    """
    ok, order, cell_of, starts, dims, coords, hashed = build_cells_into(q, sensed, cutoff, max_cells, work)
    if not ok or not np.isfinite(cutoff):
        return np.nan
    dim = q.shape[1]
    best = np.inf
    n_s = 0
    for a in range(order.shape[0]):
        if a == 0 or coords[a, 0] != coords[a - 1, 0] or coords[a, 1] != coords[a - 1, 1] or coords[a, 2] != coords[a - 1, 2]:
            n_s = neighbour_slices(coords[a, 0], coords[a, 1], coords[a, 2], dim, starts, dims, hashed, slices[0], slices[1])
        i = order[a]
        for s in range(n_s):
            for b in range(max(slices[0, s], a + 1), slices[1, s]):  # each pair once: (x − y)² = (y − x)²
                j = order[b]
                sq = 0.0
                for k in range(dim):
                    sq += (q[j, k] - q[i, k]) ** 2
                if sq < best:
                    best = sq
    if not best < cutoff * cutoff:
        return -1.0
    return best


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def closest_pair_sq(q, sensed, cutoff, max_cells, work, slices):
    """Smallest squared distance between two sensed agents, from cell lists of growing side.

    :func:`closest_pair_sq_cells` with side ``cutoff``, doubled until some
    pair is closer than the side; exact (the all-pairs minimum bit for bit).

    Parameters
    ----------
    q, sensed, max_cells, work, slices
        As in :func:`closest_pair_sq_cells`.
    cutoff : float
        First cell side (> 0).

    Returns
    -------
    sq : float
        The smallest squared distance; ``inf`` with fewer than two sensed
        agents; NaN when a position is not finite or the side overflows (the
        caller then tests every pair).
    side : float
        The side at which it was found.
    """
    m = 0
    for i in range(q.shape[0]):
        m += sensed[i]
    if m < 2:
        return np.inf, cutoff
    side = cutoff
    while True:
        sq = closest_pair_sq_cells(q, sensed, side, max_cells, work, slices)
        if sq >= 0.0 or np.isnan(sq):
            return sq, side
        side *= 2.0


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def neighbour_pairs(q, sensed, cutoff, max_cells):
    """Every unordered pair of sensed agents closer than ``cutoff``, each once.

    Parameters
    ----------
    q : ndarray, shape (N, D)
    sensed : ndarray of bool, shape (N,)
    cutoff : float
    max_cells : int

    Returns
    -------
    ok : bool
        False when a sensed position is not finite (``pairs`` is then empty).
    pairs : ndarray of int64, shape (P, 2)
        ``(i, j)`` with ``i < j`` and ``‖q_j − q_i‖ < cutoff``, in no fixed order.
    """
    ok, order, cell_of, starts, dims, coords, hashed = build_cells(q, sensed, cutoff, max_cells)
    dim = q.shape[1]
    cut_sq = cutoff * cutoff
    cap = 16
    out = np.empty((cap, 2), dtype=np.int64)
    n_out = 0
    if not ok:
        return False, out[:0]
    lo_s = np.empty(27, dtype=np.int64)
    hi_s = np.empty(27, dtype=np.int64)
    for a in range(order.shape[0]):
        i = order[a]
        n_s = neighbour_slices(coords[a, 0], coords[a, 1], coords[a, 2], dim, starts, dims, hashed, lo_s, hi_s)
        for s in range(n_s):
            for b in range(lo_s[s], hi_s[s]):
                j = order[b]
                if j <= i:
                    continue
                sq = 0.0
                for k in range(dim):
                    d = q[j, k] - q[i, k]
                    sq += d * d
                if sq < cut_sq:
                    if n_out == cap:
                        cap *= 2
                        grown = np.empty((cap, 2), dtype=np.int64)
                        grown[:n_out] = out[:n_out]
                        out = grown
                    out[n_out, 0] = i
                    out[n_out, 1] = j
                    n_out += 1
    return True, out[:n_out].copy()
