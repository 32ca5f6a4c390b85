"""The control law of eq. 4 as a sum of terms, each returning accelerations.

Each term is a callable ``term(ctx) -> u`` with ``u`` of shape ``(B, N, D)``;
the controller is their sum. This module holds the α term (agent–agent) and
the γ term (agent–leader) together with the single-circle leader action. The
β term (obstacles) lives in its own module and plugs in the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Protocol

import numpy as np

from ..formation import Formation
from ..geometry import interaction_range
from ..law import Variant
from ..pairs import DensePairs, PairBackend
from ..params import BatchParams
from ..potentials import phi, phi_L, phi_alpha_L, rho_h, sigma_norm_scalar

__all__ = [
    "StepContext",
    "ControlTerm",
    "AccelerationFilter",
    "LeaderAction",
    "SingleCircleAction",
    "AlphaTerm",
    "GammaTerm",
    "alpha_law",
]


@dataclass(frozen=True)
class StepContext:
    """Everything a control term may read at one step.

    Attributes
    ----------
    q, p : ndarray, shape (B, N, D)
    sensed : ndarray of bool, shape (B, N)
        Agents that others perceive as neighbours (alive agents, plus failed
        ones in ``frozen`` failure mode).
    active : ndarray of bool, shape (B, N)
        Agents that are controlled (alive).
    t : float
    q_r, p_r : ndarray, shape (B, D)
        Leader position and velocity.
    params : BatchParams
    formation : Formation
    """

    q: np.ndarray
    p: np.ndarray
    sensed: np.ndarray
    active: np.ndarray
    t: float
    q_r: np.ndarray
    p_r: np.ndarray
    params: BatchParams
    formation: Formation


class ControlTerm(Protocol):
    """One term of eq. 4: ``term(ctx) -> u`` of shape ``(B, N, D)``."""

    def __call__(self, ctx: StepContext) -> np.ndarray: ...


class AccelerationFilter(Protocol):
    """A map applied to the summed commanded acceleration of eq. 4 before the step.

    ``filter(ctx, u, dt, integrator) -> u`` with ``u`` of shape (B, N, D); it
    may use ``dt`` and the integrator to reason about the positions the step
    produces (e.g. :class:`flockform.terms.safety.SafetyFilter`).
    """

    def __call__(self, ctx: StepContext, u: np.ndarray, dt: float, integrator: str) -> np.ndarray: ...


class LeaderAction(Protocol):
    """Leader action function φ_αL as a plain function of ``(z, t)``.

    ``action(z, t, ctx)`` returns φ_αL at σ-norm leader distances ``z`` of shape
    ``(B, N)``; ``ctx`` carries the per-batch geometry (d_L, ε_L, …).
    """

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray: ...


@dataclass(frozen=True)
class SingleCircleAction:
    """φ_αL(z) = φ_L(z − d_αL) without cut-off (eq. 5, Assumptions 1–2).

    Attributes
    ----------
    sigmoid : {"paper", "authors"}
        ``model.leader_sigmoid``: the sigmoid argument is
        ``a_σL (z − d_αL)/d_αL + c_L`` (Assumption 2, ``paper``) or
        ``(z − d_αL)/d_L + c_L`` with the current Euclidean d_L (``authors``).
    """

    sigmoid: Variant = "paper"

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray:
        prm = ctx.params
        d_alpha_L = sigma_norm_scalar(ctx.formation.d_L, prm.eps_L)[:, None]
        if self.sigmoid == "authors":
            # φ_L(u) with the slope a_σL/d_αL of Assumption 2 replaced by 1/d_L
            return phi_L(z - d_alpha_L, prm.a_L[:, None], prm.b_L[:, None], ctx.formation.d_L[:, None], 1.0)
        return phi_alpha_L(z, d_alpha_L, prm.a_L[:, None], prm.b_L[:, None], prm.a_sigma_L[:, None])


def alpha_law(sq: np.ndarray, prm: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise law of the α term of eq. 4 for squared distances ``sq``.

    With ``z = ‖q_j − q_i‖_σ`` and ``s = sqrt(1 + ε‖q_j − q_i‖²)``:

    * gradient coefficient ``c1α φ_α(z) / s``, so that multiplying by
      ``q_j − q_i`` gives ``c1α φ_α(z) n_ij`` (eq. 5); the sigmoid inside
      ``φ_α`` is evaluated at ``(z − d_α) / w`` with ``w = 1`` as printed in
      eq. 5, or ``w = d`` for the authors' ``model.alpha_sigmoid``;
    * with ``unit_repulsion`` (the robust law, a value ``g > 0``), where
      φ_α < 0 the gradient coefficient is ``c1α φ_α(z) g / ‖q_j − q_i‖``
      instead, i.e. the repulsion acts along the unit vector with the σ-gradient
      magnitude ``g = d / sqrt(1 + ε d²)`` it has at the polygon spacing;
    * consensus coefficient ``c2α a_ij(q)`` with ``a_ij = ρ_h(z / r_α)`` (eq. 5).

    The bump ``ρ_h(z / r_α)`` is computed once and shared by both, since
    ``φ_α(z) = ρ_h(z / r_α) φ(z − d_α)``.

    Parameters
    ----------
    sq : ndarray, any shape
    prm : mapping with keys ``eps, d_alpha, r_alpha, a, b, h, c1, c2`` and
        ``width`` (the divisor w above), optionally ``unit_repulsion`` (g
        above), each broadcastable to ``sq``.

    Returns
    -------
    c_q, c_p : ndarray, each of the shape of ``sq``
    """
    s = np.sqrt(1.0 + prm["eps"] * sq)
    z = (s - 1.0) / prm["eps"]
    bump = rho_h(z / prm["r_alpha"], prm["h"])
    action = phi((z - prm["d_alpha"]) / prm["width"], prm["a"], prm["b"])
    c_q = prm["c1"] * bump * action / s
    rep = prm.get("unit_repulsion")
    if rep is not None:
        # robust law: repulsion along (q_j − q_i)/‖q_j − q_i‖ times g = d/sqrt(1 + ε d²)
        unit = prm["c1"] * bump * action * rep / np.sqrt(np.maximum(sq, 1e-300))
        c_q = np.where((action < 0) & (rep > 0), unit, c_q)
    c_p = prm["c2"] * bump
    return c_q, c_p


@dataclass(frozen=True)
class AlphaTerm:
    """α term of eq. 4: ``c1α Σ φ_α(‖q_j − q_i‖_σ) n_ij + c2α Σ a_ij (p_j − p_i)``.

    The sums run over sensed neighbours j with ``‖q_j − q_i‖ < r`` (eq. 1);
    outside that range ρ_h makes both terms zero, so a backend may skip those
    pairs. ``d_α = ‖d‖_σ`` and ``r_α = ‖κ d‖_σ`` follow the formation's current d.

    Attributes
    ----------
    backend : PairBackend
    sigmoid : {"paper", "authors"}
        ``model.alpha_sigmoid``: ``φ(z − d_α)`` as printed in eq. 5, or the
        authors' ``φ((z − d_α)/d)`` with the current Euclidean spacing d.
    """

    backend: PairBackend = DensePairs()
    sigmoid: Variant = "paper"
    #: The robust law's unit-vector repulsion (``LawOptions.alpha_unit_repulsion``).
    unit_repulsion: bool = False

    def __call__(self, ctx: StepContext) -> np.ndarray:
        prm = ctx.params
        d = ctx.formation.spacing
        r = interaction_range(d, prm.kappa)
        law_params = {
            "eps": prm.eps,
            "d_alpha": sigma_norm_scalar(d, prm.eps),
            "r_alpha": sigma_norm_scalar(r, prm.eps),
            "a": prm.a,
            "b": prm.b,
            "h": prm.h,
            "c1": prm.c1_alpha,
            "c2": prm.c2_alpha,
            "width": d if self.sigmoid == "authors" else np.ones_like(d),
        }
        if self.unit_repulsion:
            law_params["unit_repulsion"] = d / np.sqrt(1.0 + prm.eps * d * d)
        return self.backend.pair_sum(ctx.q, ctx.p, ctx.sensed, alpha_law, law_params, r)


#: δ² of the split leader damping (GammaTerm.tangential), in m².
RADIAL_DELTA_SQ = 1e-6


@dataclass(frozen=True)
class GammaTerm:
    """γ term of eq. 4: ``−c1γ φ_αL(‖q_i − q_r‖_σ) n_{i,r} − c2γ (p_i − p_r)``.

    ``n_{i,r} = (q_i − q_r) / sqrt(1 + ε_L ‖q_i − q_r‖²)`` points from the
    leader to the agent (reading 1, docs/readings.md), so the term attracts agents outside the
    ring of radius d_L and repels those inside. The σ-norm uses ε_L.
    """

    action: LeaderAction = SingleCircleAction()
    #: None: the paper's damping ``−c2γ (p_i − p_r)``. A gain ``c_t``: the
    #: robust mode's split damping ``−c2γ v_rad − c_t v_tan`` with
    #: ``v_rad = ((p_i − p_r)·(q_i − q_r)) (q_i − q_r) / (‖q_i − q_r‖² + δ²)``,
    #: ``v_tan = (p_i − p_r) − v_rad`` and ``δ = 1e-3`` m (smooth at the leader).
    tangential: float | None = None

    def __call__(self, ctx: StepContext) -> np.ndarray:
        prm = ctx.params
        rel = ctx.q - ctx.q_r[:, None, :]
        eps_L = prm.eps_L[:, None]
        sq = np.einsum("bnd,bnd->bn", rel, rel)
        s = np.sqrt(1.0 + eps_L * sq)
        z = (s - 1.0) / eps_L
        grad = (prm.c1_gamma[:, None] * self.action(z, ctx.t, ctx) / s)[..., None] * rel
        v = ctx.p - ctx.p_r[:, None, :]
        if self.tangential is None:
            return -grad - prm.c2_gamma[:, None, None] * v
        v_rad = (np.einsum("bnd,bnd->bn", v, rel) / (sq + RADIAL_DELTA_SQ))[..., None] * rel
        return -grad - prm.c2_gamma[:, None, None] * v_rad - self.tangential * (v - v_rad)
