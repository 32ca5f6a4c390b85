"""The hole-filling rule of the robust mode (``model.hole_filling``): agents on the circle slide into holes.

Not in the paper (docs/robust.md, "The method, argued", item 7). A large ring (N in the
hundreds) forms in pieces: where two pieces meet, a gap wider than the α range
r can stay open, because no α force acts across it and the ring's α pressure
on it falls like 1/N. The rule, in 2-D about the leader q_r: order the sensed
agents by their angle ``θ_i = atan2(q_i − q_r)``; an agent within
``HOLE_BAND · d_L`` of the circle (``|‖q_i − q_r‖ − d_L| < 0.02 d_L``) whose
next agent counter-clockwise is farther than r moves counter-clockwise, and
one whose previous agent is farther than r moves clockwise:

    u_i += c_h (H_i⁺ − H_i⁻) t_i,    t_i = (−(q_i − q_r)_y, (q_i − q_r)_x) / ‖q_i − q_r‖,

with ``H_i^± = 1`` when that neighbour is farther than r (both: no push). In a
formed polygon every gap is d < r, so the rule is silent there. It uses the
angular order of the agents about the leader, which the leader (or the agents,
knowing the leader's position) can form; like the failure supervisor's N, that
is knowledge beyond the α neighbourhood.

:func:`flockform.terms.holes_numba.hole_filling_rows` is the compiled form
used by :func:`flockform.engine.fused.simulate_fused`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry import interaction_range
from .control import StepContext

__all__ = ["HOLE_BAND", "HoleFillingTerm", "hole_push"]

#: The rule acts on agents within this fraction of d_L of the circle.
HOLE_BAND = 0.02


def hole_push(q: np.ndarray, q_r: np.ndarray, sensed: np.ndarray, d_L: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``H_i⁺ − H_i⁻`` of the rule (module docstring) for every agent, shape ``(B, N)``, in ``{−1, 0, 1}``.

    Parameters
    ----------
    q : ndarray, shape (B, N, 2)
    q_r : ndarray, shape (B, 2)
        Leader position.
    sensed : ndarray of bool, shape (B, N)
        Agents that take part (the others get 0 and are not neighbours).
    d_L, r : ndarray, shape (B,)
        Circle radius and α range.

    Returns
    -------
    ndarray of float, shape (B, N)
    """
    B, N, _ = q.shape
    rel = q - q_r[:, None, :]
    ang = np.where(sensed, np.arctan2(rel[..., 1], rel[..., 0]), np.inf)
    order = np.argsort(ang, axis=1, kind="stable")  # sensed agents first, by angle
    m = sensed.sum(axis=1)[:, None]
    pos = np.arange(N)[None, :]
    nxt = np.where(pos + 1 < m, pos + 1, 0)
    prv = np.where(pos >= 1, pos - 1, m - 1)
    qs = np.take_along_axis(q, order[..., None], axis=1)
    gap_next = np.linalg.norm(np.take_along_axis(qs, nxt[..., None], axis=1) - qs, axis=-1)
    gap_prev = np.linalg.norm(np.take_along_axis(qs, np.maximum(prv, 0)[..., None], axis=1) - qs, axis=-1)
    rad = np.take_along_axis(np.linalg.norm(rel, axis=-1), order, axis=1)
    on = (pos < m) & (np.abs(rad - d_L[:, None]) < HOLE_BAND * d_L[:, None])
    push_sorted = np.where(on, (gap_next > r[:, None]).astype(float) - (gap_prev > r[:, None]).astype(float), 0.0)
    push = np.empty((B, N))
    np.put_along_axis(push, order, push_sorted, axis=1)
    return push


@dataclass(frozen=True)
class HoleFillingTerm:
    """The hole-filling rule as a control term: ``c_h (H_i⁺ − H_i⁻) t_i`` (module docstring), shape ``(B, N, 2)``.

    Attributes
    ----------
    gain : float
        c_h in m/s² (``model.hole_filling``), > 0.
    """

    gain: float

    def __call__(self, ctx: StepContext) -> np.ndarray:
        q = ctx.q
        if q.shape[-1] != 2:
            raise InputError(f"model.hole_filling needs 2-D agents (agents.dim = 2); got dimension {q.shape[-1]}")
        r = interaction_range(ctx.formation.spacing, ctx.params.kappa)
        push = hole_push(q, ctx.q_r, ctx.sensed, ctx.formation.d_L, r)
        rel = q - ctx.q_r[:, None, :]
        rad = np.maximum(np.linalg.norm(rel, axis=-1, keepdims=True), 1e-300)  # push is 0 off the circle
        tangent = np.stack([-rel[..., 1], rel[..., 0]], axis=-1) / rad
        return self.gain * push[..., None] * tangent
