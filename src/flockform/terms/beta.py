"""The β term of eq. 4: agent–obstacle repulsion through β-agents (OS06 Sec. VII, Algorithm 3).

``u_i^β = c1β Σ_{k∈N_i^β} φ_β(‖q̂_{i,k} − q_i‖_σ) n̂_{i,k} + c2β Σ_{k∈N_i^β} b_{i,k}(q) (p̂_{i,k} − p_i)``

with ``n̂_{i,k} = (q̂_{i,k} − q_i)/sqrt(1 + ε‖q̂_{i,k} − q_i‖²)`` (eq. 5),
``φ_β(z) = ρ_{hβ}(z/d_β)(σ1(z − d_β) − 1)`` (eq. 5) and
``b_{i,k} = ρ_{hβ}(‖q̂_{i,k} − q_i‖_σ / d_β)``. The paper writes ``d_α`` in
``b_{i,k}``; Olfati-Saber (OS06 Sec. VII) uses ``d_β``, which is what is used
here (reading 2, docs/readings.md). The β-neighbours are ``N_i^β = {k : ‖q̂_{i,k} − q_i‖ < r′}``
(OS06 Sec. VII), with ``d_β = ‖d′‖_σ``, ``d′ = 0.6 d``, ``r′ = 1.2 d′`` and
``h_β = 0.9`` by default (reading 3, docs/readings.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .control import StepContext
from ..law import Variant
from ..obstacles import BETA_SPACINGS, BetaSpacing, ObstacleField, ObstaclesConfig
from ..potentials import rho_h, sigma1, sigma_norm_scalar
from ..errors import InputError

__all__ = ["BetaSettings", "BetaInteraction", "beta_interaction", "BetaTerm"]


@dataclass(frozen=True)
class BetaSettings:
    """How the β interaction scales with the formation spacing.

    Attributes
    ----------
    d_prime_ratio : float
        ``d′ = d_prime_ratio · d`` (OS06: 0.6).
    r_prime_ratio : float
        ``r′ = r_prime_ratio · d′`` (OS06: 1.2).
    h_beta : float
        Bump parameter of ``φ_β`` and ``b_{i,k}`` (OS06: 0.9).
    spacing : {"current", "nominal"}
        Whether d′ follows d(t) (failures and size scaling change it) or stays
        at ``nominal_spacing``.
    nominal_spacing : ndarray, shape (B,), optional
        d at t = 0; required when ``spacing == "nominal"``.
    d_prime : float, optional
        A fixed d′ in length units; when set, ``d_prime_ratio`` and
        ``spacing`` are not used.
    """

    d_prime_ratio: float = 0.6
    r_prime_ratio: float = 1.2
    h_beta: float = 0.9
    spacing: BetaSpacing = "current"
    nominal_spacing: np.ndarray | None = None
    d_prime: float | None = None

    def __post_init__(self) -> None:
        if not 0 < self.d_prime_ratio < 2:
            raise InputError(f"d_prime_ratio must be in (0, 2); got {self.d_prime_ratio}")
        if not 1 < self.r_prime_ratio < 2:
            raise InputError(f"r_prime_ratio must be in (1, 2); got {self.r_prime_ratio}")
        if not 0 < self.h_beta < 1:
            raise InputError(f"h_beta must be in (0, 1); got {self.h_beta}")
        if self.spacing not in BETA_SPACINGS:
            raise InputError(f"spacing must be one of {BETA_SPACINGS}; got {self.spacing!r}")
        if self.d_prime is not None and not (np.isfinite(self.d_prime) and self.d_prime > 0):
            raise InputError(f"d_prime must be a finite number > 0; got {self.d_prime}")
        if self.spacing == "nominal" and self.nominal_spacing is None:
            raise InputError("nominal_spacing is required when spacing == 'nominal'")

    @classmethod
    def from_config(cls, cfg: ObstaclesConfig, nominal_spacing: np.ndarray) -> "BetaSettings":
        """Settings of an ``[obstacles]`` table; ``nominal_spacing`` (B,) is d at t = 0."""
        return cls(cfg.d_prime_ratio, cfg.r_prime_ratio, cfg.h_beta, cfg.spacing, np.asarray(nominal_spacing, dtype=float), cfg.d_prime)

    def ranges(self, spacing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(d′, r′)``, each of shape (B,), for the current spacing d(t) of shape (B,)."""
        if self.d_prime is not None:
            d_prime = np.full(np.shape(spacing), float(self.d_prime))
            return d_prime, self.r_prime_ratio * d_prime
        d = self.nominal_spacing if self.spacing == "nominal" else spacing
        d_prime = self.d_prime_ratio * np.asarray(d, dtype=float)
        return d_prime, self.r_prime_ratio * d_prime


@dataclass(frozen=True)
class BetaInteraction:
    """Per agent–obstacle quantities of the β term, each with leading shape (B, N, K).

    Attributes
    ----------
    rel : ndarray, shape (B, N, K, D)
        ``q̂_{i,k} − q_i``.
    p_hat : ndarray, shape (B, N, K, D)
    s : ndarray, shape (B, N, K)
        ``sqrt(1 + ε‖q̂_{i,k} − q_i‖²)``.
    phi : ndarray, shape (B, N, K)
        ``φ_β(‖q̂_{i,k} − q_i‖_σ)``, zero outside ``N_i^β`` and for inactive agents.
    b : ndarray, shape (B, N, K)
        ``b_{i,k}(q)``, zero outside ``N_i^β`` and for inactive agents.
    neighbour : ndarray of bool, shape (B, N, K)
        ``k ∈ N_i^β``: ``‖q̂_{i,k} − q_i‖ < r′`` for an active agent i.
    """

    rel: np.ndarray
    p_hat: np.ndarray
    s: np.ndarray
    phi: np.ndarray
    b: np.ndarray
    neighbour: np.ndarray


def beta_interaction(field: ObstacleField, settings: BetaSettings, ctx: StepContext) -> BetaInteraction:
    """Evaluate the β-agents and the scalar laws of the β term at one step (eqs. 4–6; OS06 eqs. 39–40 for q̂, p̂).

    Parameters
    ----------
    field : ObstacleField
    settings : BetaSettings
    ctx : StepContext
        Positions and velocities (B, N, D), ε (B,), the current spacing d(t) (B,).

    Returns
    -------
    BetaInteraction
    """
    q_hat, p_hat = field.project(ctx.q, ctx.p, ctx.t)
    rel = q_hat - ctx.q[:, :, None, :]
    sq = np.einsum("bnkd,bnkd->bnk", rel, rel)
    eps = ctx.params.eps[:, None, None]
    s = np.sqrt(1.0 + eps * sq)
    z = (s - 1.0) / eps
    d_prime, r_prime = settings.ranges(ctx.formation.spacing)
    d_beta = sigma_norm_scalar(d_prime, ctx.params.eps)[:, None, None]
    neighbour = (sq < (r_prime**2)[:, None, None]) & ctx.active[:, :, None]
    bump = np.where(neighbour, rho_h(z / d_beta, settings.h_beta), 0.0)
    phi = bump * (sigma1(z - d_beta) - 1.0)
    return BetaInteraction(rel=rel, p_hat=p_hat, s=s, phi=phi, b=bump, neighbour=neighbour)


@dataclass(frozen=True)
class BetaTerm:
    """β term of eq. 4 for an :class:`~flockform.obstacles.ObstacleField` (module docstring).

    Returns accelerations of shape (B, N, D); zero for agents farther than d′
    from every obstacle surface (φ_β and b_{i,k} vanish there).

    Attributes
    ----------
    field : ObstacleField
    settings : BetaSettings
    velocity : {"paper", "authors"}
        ``model.beta_velocity``: the velocity sum uses the projected β-agent
        velocity ``p̂_{i,k}`` (``paper``, OS06 eq. 40) or ``p̂_{i,k} = 0``, i.e.
        pure damping ``−c2β Σ_k b_{i,k} p_i`` (``authors``).
    """

    field: ObstacleField
    settings: BetaSettings = BetaSettings()
    velocity: Variant = "paper"

    def __call__(self, ctx: StepContext) -> np.ndarray:
        inter = beta_interaction(self.field, self.settings, ctx)
        prm = ctx.params
        gradient = np.einsum("bnk,bnkd->bnd", inter.phi / inter.s, inter.rel)
        if self.velocity == "authors":
            damping = -inter.b.sum(axis=2)[..., None] * ctx.p
        else:
            damping = np.einsum("bnk,bnkd->bnd", inter.b, inter.p_hat - ctx.p[:, :, None, :])
        return prm.c1_beta[:, None, None] * gradient + prm.c2_beta[:, None, None] * damping
