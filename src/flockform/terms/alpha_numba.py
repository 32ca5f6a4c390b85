"""The α term of eq. 4 as a compiled control term."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..law import LawOptions, Variant
from .control import StepContext
from .kernels import alpha_member, member_coefficients

__all__ = ["NumbaAlphaTerm"]


@njit(cache=False)
def _alpha_batch(q, p, sensed, coeffs):
    """α accelerations of every member, shape ``(B, N, D)`` (eq. 4, first two sums).

    Serial on purpose: one step is too short to pay for waking a thread team,
    and with a busy core a threaded step would stall.
    """
    out = np.zeros(q.shape)
    for b in range(q.shape[0]):
        alpha_member(q[b], p[b], sensed[b], coeffs[b], out[b])
    return out


@dataclass(frozen=True)
class NumbaAlphaTerm:
    """Drop-in :class:`flockform.terms.control.AlphaTerm` computed by a compiled loop over (b, i, j).

    Same law (:func:`flockform.terms.control.alpha_law`) and masks: only pairs of
    sensed agents within ``r = κ d`` (eq. 1) contribute; ``d`` follows the
    formation's current spacing (eq. 8). ``sigmoid`` is ``model.alpha_sigmoid``
    (:class:`flockform.control.AlphaTerm`).
    """

    sigmoid: Variant = "paper"
    #: The robust law's unit-vector repulsion (``LawOptions.alpha_unit_repulsion``).
    unit_repulsion: bool = False
    name = "numba"

    def __call__(self, ctx: StepContext) -> np.ndarray:
        law = LawOptions(alpha_sigmoid=self.sigmoid, alpha_unit_repulsion=self.unit_repulsion)
        coeffs = member_coefficients(ctx.params, ctx.formation.spacing, ctx.formation.d_L, law)
        q = np.ascontiguousarray(ctx.q, dtype=np.float64)
        p = np.ascontiguousarray(ctx.p, dtype=np.float64)
        sensed = np.ascontiguousarray(ctx.sensed, dtype=np.bool_)
        return _alpha_batch(q, p, sensed, coeffs)
