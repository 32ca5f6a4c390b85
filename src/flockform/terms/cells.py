"""Cell-list neighbour search, compiled with numba (2-D and 3-D).

The α term of eq. 4 sums only over neighbours within the Euclidean range
``r = κ d`` (eq. 1). A cell list finds them in ``O(N)`` per step instead of
testing all ``N (N − 1) / 2`` pairs:

1. the bounding box of the sensed agents is cut into a grid of cubic cells of
   side ``w ≥ r`` (so every neighbour of an agent lies in its own cell or one
   of the ``3^D − 1`` cells around it); when the box is so large, relative to
   ``r``, that the grid would hold more than ``max_cells`` cells, ``w`` is
   doubled until it does not (the search stays exact, only slower for very
   sparse, spread-out swarms);
2. the sensed agents are sorted by cell with a counting sort: ``order`` lists
   agent indices cell by cell and ``starts[c] : starts[c + 1]`` is the slice of
   cell ``c``.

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

__all__ = ["build_cells", "neighbour_pairs", "default_max_cells", "cell_coords"]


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


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def build_cells(q, sensed, cutoff, max_cells):
    """Sort the sensed agents into a grid of cells of side ``≥ cutoff``.

    Parameters
    ----------
    q : ndarray, shape (N, D), D in {2, 3}
    sensed : ndarray of bool, shape (N,)
    cutoff : float
        Interaction range ``r`` (> 0).
    max_cells : int
        Upper bound on the number of cells.

    Returns
    -------
    ok : bool
        False when a sensed position is not finite (nothing else is valid then).
    order : ndarray of int64, shape (M,)
        The M sensed agents, sorted by cell.
    cell_of : ndarray of int64, shape (M,)
        Cell index of ``order[k]``.
    starts : ndarray of int64, shape (C + 1,)
        ``order[starts[c]:starts[c + 1]]`` are the agents of cell c.
    dims : ndarray of int64, shape (3,)
        Grid size per axis (1 on the unused third axis in 2-D); cell
        ``c = x + dims[0] (y + dims[1] z)``.
    """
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
    order = np.empty(m, dtype=np.int64)
    cell_of = np.empty(m, dtype=np.int64)
    if m == 0:
        return True, order, cell_of, np.zeros(2, dtype=np.int64), dims
    if not finite:
        return False, order, cell_of, np.zeros(2, dtype=np.int64), dims
    width = cutoff
    if not (width > 0.0 and np.isfinite(width)):
        return False, order, cell_of, np.zeros(2, dtype=np.int64), dims
    while True:
        total = 1.0
        for k in range(dim):
            total *= np.floor((hi[k] - lo[k]) / width) + 1.0
        if total <= max_cells:
            break
        width *= 2.0
    inv_w = 1.0 / width
    n_cells = 1
    for k in range(dim):
        dims[k] = np.int64(np.floor((hi[k] - lo[k]) * inv_w)) + 1
        n_cells *= dims[k]
    counts = np.zeros(n_cells + 1, dtype=np.int64)
    k_out = 0
    for i in range(n):
        if sensed[i]:
            c = 0
            stride = 1
            for k in range(dim):
                ck = np.int64((q[i, k] - lo[k]) * inv_w)
                if ck >= dims[k]:  # round-off at the upper edge
                    ck = dims[k] - 1
                c += ck * stride
                stride *= dims[k]
            cell_of[k_out] = c
            counts[c + 1] += 1
            k_out += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    starts = counts.copy()
    fill = counts[:-1].copy()
    k_out = 0
    sorted_cell = np.empty(m, dtype=np.int64)
    for i in range(n):
        if sensed[i]:
            c = cell_of[k_out]
            order[fill[c]] = i
            sorted_cell[fill[c]] = c
            fill[c] += 1
            k_out += 1
    return True, order, sorted_cell, starts, dims


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def cell_coords(c, dims):
    """Grid coordinates ``(x, y, z)`` of cell index ``c``."""
    x = c % dims[0]
    rest = c // dims[0]
    return x, rest % dims[1], rest // dims[1]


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
    ok, order, cell_of, starts, dims = build_cells(q, sensed, cutoff, max_cells)
    dim = q.shape[1]
    cut_sq = cutoff * cutoff
    cap = 16
    out = np.empty((cap, 2), dtype=np.int64)
    n_out = 0
    if not ok:
        return False, out[:0]
    zr = 1 if dim == 3 else 0
    for a in range(order.shape[0]):
        i = order[a]
        cx, cy, cz = cell_coords(cell_of[a], dims)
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
                    c = x + dims[0] * (y + dims[1] * z)
                    for b in range(starts[c], starts[c + 1]):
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
