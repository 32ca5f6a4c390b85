"""The hole-filling rule of :mod:`flockform.terms.holes`, compiled for one batch member."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..jitcache import JIT_CACHE
from .holes import HOLE_BAND
from .kernels import I_D_L, I_HOLE_C, I_R

__all__ = ["hole_filling_rows"]

_BAND = HOLE_BAND


@njit(cache=JIT_CACHE, error_model="numpy", nogil=True)
def hole_filling_rows(q, q_r, c, out):
    """Add ``c_h (H_i⁺ − H_i⁻) t_i`` of :class:`flockform.terms.holes.HoleFillingTerm` to every row of ``out``.

    Every agent takes part (the fused kernel has no failures); the order of
    the rows does not matter (the agents are sorted by angle about ``q_r``).

    Parameters
    ----------
    q : ndarray, shape (N, 2)
    q_r : ndarray, shape (2,)
    c : ndarray, shape (N_COEFFS,)
        ``c[I_HOLE_C]`` (c_h), ``c[I_D_L]`` and ``c[I_R]`` are read.
    out : ndarray, shape (N, 2), updated in place
    """
    n = q.shape[0]
    gain = c[I_HOLE_C]
    d_L = c[I_D_L]
    r = c[I_R]
    ang = np.empty(n)
    for i in range(n):
        ang[i] = math.atan2(q[i, 1] - q_r[1], q[i, 0] - q_r[0])
    order = np.argsort(ang, kind="mergesort")
    for k in range(n):
        i = order[k]
        x0 = q[i, 0] - q_r[0]
        x1 = q[i, 1] - q_r[1]
        rad = math.sqrt(x0 * x0 + x1 * x1)
        if not abs(rad - d_L) < _BAND * d_L:
            continue
        j = order[k + 1] if k + 1 < n else order[0]
        m = order[k - 1] if k >= 1 else order[n - 1]
        gap_next = math.sqrt((q[j, 0] - q[i, 0]) ** 2 + (q[j, 1] - q[i, 1]) ** 2)
        gap_prev = math.sqrt((q[m, 0] - q[i, 0]) ** 2 + (q[m, 1] - q[i, 1]) ** 2)
        push = (1.0 if gap_next > r else 0.0) - (1.0 if gap_prev > r else 0.0)
        if push != 0.0:
            out[i, 0] += gain * push * (-x1 / rad)
            out[i, 1] += gain * push * (x0 / rad)
