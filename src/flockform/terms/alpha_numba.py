"""The α term of eq. 4 as a compiled control term."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ..jitcache import JIT_CACHE
from ..law import LawOptions, Variant
from .cells import default_max_cells
from .control import GammaTerm, SingleCircleAction, StepContext
from .kernels import CELL_MIN_N, PARALLEL_MIN_N, alpha_cells, alpha_cells_parallel, alpha_member, gamma_member, gamma_rows, member_coefficients

__all__ = ["NumbaAlphaTerm", "NumbaGammaTerm", "chunks_for", "spill_slices"]


@njit(cache=JIT_CACHE, error_model="numpy")
def _alpha_batch(q, p, sensed, coeffs):
    """α accelerations of every member by testing every pair, shape ``(B, N, D)`` (eq. 4, first two sums).

    Serial on purpose: for the small N this is used for, one step is too short
    to pay for waking a thread team, and with a busy core a threaded step would stall.
    """
    out = np.zeros(q.shape)
    for b in range(q.shape[0]):
        alpha_member(q[b], p[b], sensed[b], coeffs[b], out[b])
    return out


def chunks_for(n_agents: int) -> int:
    """Number of agent slices a threaded cell-list kernel hands out: 8 per thread, at most one per 64 agents.

    Parameters
    ----------
    n_agents : int
        N, the agents of the run.

    Returns
    -------
    int
        At least 1.
    """
    return max(1, min(8 * numba.get_num_threads(), n_agents // 64))


def spill_slices() -> int:
    """Contiguous slices of cell-sorted agents for the threaded half-shell α sums: ``max(4, threads)``.

    Each slice has its own spill array (:func:`flockform.terms.kernels._cell_rows`),
    and the order in which the spills are added depends on the slices only, so
    with up to 4 threads every thread count gives the same numbers bit for bit.

    Returns
    -------
    int
    """
    return max(4, numba.get_num_threads())


@dataclass(frozen=True)
class NumbaAlphaTerm:
    """Drop-in :class:`flockform.terms.control.AlphaTerm` computed by compiled loops.

    Same law (:func:`flockform.terms.control.alpha_law`) and masks: only pairs of
    sensed agents within ``r = κ d`` (eq. 1) contribute; ``d`` follows the
    formation's current spacing (eq. 8).

    Below ``cell_min_n`` agents every pair is tested (one thread, all batch
    members); from ``cell_min_n`` on, each member's neighbours come from a cell
    list (:mod:`flockform.terms.cells`), and from
    :data:`flockform.terms.kernels.PARALLEL_MIN_N` on its agents are spread
    over numba's threads, so a single large swarm uses every core.

    Attributes
    ----------
    cell_min_n : int
        Smallest N that uses the cell list (default
        :data:`flockform.terms.kernels.CELL_MIN_N`).
    sigmoid : {"paper", "authors"}
        ``model.alpha_sigmoid`` (:class:`flockform.terms.control.AlphaTerm`).
    """

    cell_min_n: int = CELL_MIN_N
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
        B, N, _ = q.shape
        if N < self.cell_min_n:
            return _alpha_batch(q, p, sensed, coeffs)
        out = np.zeros(q.shape)
        max_cells, n_slices = default_max_cells(N), spill_slices()
        for b in range(B):
            if N < PARALLEL_MIN_N:
                alpha_cells(q[b], p[b], sensed[b], coeffs[b], out[b], max_cells)
            else:
                alpha_cells_parallel(q[b], p[b], sensed[b], coeffs[b], out[b], max_cells, n_slices)
        return out


@njit(cache=JIT_CACHE, error_model="numpy")
def _gamma_batch_serial(q, p, q_r, p_r, coeffs):
    """γ accelerations of every member, shape ``(B, N, D)``, one thread (eq. 4, last term)."""
    out = np.zeros(q.shape)
    for b in range(q.shape[0]):
        gamma_member(q[b], p[b], q_r[b], p_r[b], coeffs[b], out[b])
    return out


@njit(cache=JIT_CACHE, error_model="numpy", parallel=True)
def _gamma_batch(q, p, q_r, p_r, coeffs, n_chunks):
    """γ accelerations of every member, shape ``(B, N, D)``, agents spread over threads (eq. 4, last term)."""
    B, n, _ = q.shape
    out = np.zeros(q.shape)
    chunk = (n + n_chunks - 1) // n_chunks
    for b in range(B):
        for t in prange(n_chunks):
            gamma_rows(q[b], p[b], q_r[b], p_r[b], coeffs[b], out[b], t * chunk, min(n, (t + 1) * chunk))
    return out


@dataclass(frozen=True)
class NumbaGammaTerm(GammaTerm):
    """:class:`flockform.terms.control.GammaTerm` with the single-circle action, as a threaded compiled loop.

    Used with :class:`NumbaAlphaTerm` for large N, where the NumPy γ term's
    temporaries cost more than the α sums. Any other leader action (the
    multi-circle one) falls back to the NumPy term. The action's ``sigmoid``
    (``model.leader_sigmoid``) and ``tangential`` (the robust law's split
    damping) apply.
    """

    def __call__(self, ctx: StepContext) -> np.ndarray:
        if type(self.action) is not SingleCircleAction:
            return GammaTerm.__call__(self, ctx)
        law = LawOptions(leader_sigmoid=self.action.sigmoid, c2_gamma_tangential=self.tangential)
        coeffs = member_coefficients(ctx.params, ctx.formation.spacing, ctx.formation.d_L, law)
        q = np.ascontiguousarray(ctx.q, dtype=np.float64)
        p = np.ascontiguousarray(ctx.p, dtype=np.float64)
        q_r = np.ascontiguousarray(ctx.q_r, dtype=np.float64)
        p_r = np.ascontiguousarray(ctx.p_r, dtype=np.float64)
        if q.shape[1] < PARALLEL_MIN_N:
            return _gamma_batch_serial(q, p, q_r, p_r, coeffs)
        return _gamma_batch(q, p, q_r, p_r, coeffs, chunks_for(q.shape[1]))
