"""Explicit-Euler step limit of the agent–leader mode implied by the gains (eq. 3–5).

Near the ring, an agent alone with the leader obeys, radially (r = ‖q_i − q_r‖),

    r'' = −k (r − d_L) − c r',   c = c2γ,   k = c1γ · d/dr [φ_αL(‖r‖_σ) r / sqrt(1 + ε_L r²)] at r = d_L,

the linearisation of the γ term of eq. 4 with the single-circle action of eq. 5
(Assumptions 1–2). One step of the explicit Euler scheme of eq. 3
(``q ← q + dt p; p ← p + dt u``) maps (x, v) by ``[[1, dt], [−k dt, 1 − c dt]]``;
its eigenvalues lie inside the unit circle (Jury's conditions) iff

    dt < c / k   and   k dt² − 2 c dt + 4 > 0,

that is ``dt < 4 / (c + sqrt(c² − 4k))`` when ``c² ≥ 4k`` and ``dt < c / k``
otherwise (``2 / c`` for k = 0). The semi-implicit scheme (``p`` first) maps by
``[[1 − k dt², dt(1 − c dt)], [−k dt, 1 − c dt]]`` and is stable iff
``dt < 2 / c`` and ``dt < (sqrt(c² + 4k) − c) / k``.

This is a *necessary* condition: a step above the limit makes every agent's
distance to the leader oscillate with growing amplitude; the α coupling (eq. 4)
adds damping c2α Σ a_ij and can lower the real limit further. flockform warns
before a run whose ``simulation.dt`` exceeds it (``docs/cli.md``).
"""

from __future__ import annotations

import math

from ..potentials import sigma_norm_scalar, sigmoid_offset
from ..errors import InputError

__all__ = ["euler_dt_limit", "leader_mode", "leader_dt_limit", "stability_warning"]


def euler_dt_limit(damping: float, stiffness: float, integrator: str = "euler") -> float:
    """Largest stable step of ``x'' = −k x − c x'`` under the scheme of eq. 3.

    Parameters
    ----------
    damping : float
        c > 0.
    stiffness : float
        k >= 0.
    integrator : {"euler", "semi-implicit"}

    Returns
    -------
    float
        The supremum of the stable steps: the scheme is stable for every dt below it.
    """
    c, k = float(damping), float(stiffness)
    if not (c > 0 and k >= 0 and math.isfinite(c) and math.isfinite(k)):
        raise InputError(f"damping must be > 0 and stiffness >= 0, both finite; got c={damping!r}, k={stiffness!r}")
    if integrator == "semi-implicit":
        return 2.0 / c if k == 0 else min(2.0 / c, (math.sqrt(c * c + 4.0 * k) - c) / k)
    if integrator != "euler":
        raise InputError(f"integrator must be 'euler' or 'semi-implicit'; got {integrator!r}")
    if k == 0:
        return 2.0 / c
    if c * c >= 4.0 * k:
        return 4.0 / (c + math.sqrt(c * c - 4.0 * k))
    return c / k


def leader_mode(c1_gamma: float, c2_gamma: float, a_L: float, b_L: float, eps_L: float, a_sigma_L: float, d_L: float) -> tuple[float, float]:
    """Damping c and stiffness k of the radial agent–leader mode at r = d_L.

    With ``z = ‖r‖_σ`` (ε_L), ``dz/dr = r / sqrt(1 + ε_L r²)`` and
    ``φ_αL(z) = φ_L(z − d_αL)`` (eq. 5), the radial force is ``c1γ φ_αL(z) dz/dr``;
    since ``φ_L(0) = 0`` its slope at ``d_L`` is
    ``k = c1γ φ_L'(0) (dz/dr)²`` with
    ``φ_L'(0) = ½ (a_L + b_L) a_σL / d_αL · (1 + c_L²)^(−3/2)`` (σ1' of OS06).

    Parameters
    ----------
    c1_gamma : float
    c2_gamma : float
    a_L : float
    b_L : float
    eps_L : float
    a_sigma_L : float
    d_L : float

    Returns
    -------
    (float, float)
        ``(c2γ, k)``.
    """
    d_alpha_L = float(sigma_norm_scalar(d_L, eps_L))
    c_L = float(sigmoid_offset(a_L, b_L))
    slope = 0.5 * (a_L + b_L) * a_sigma_L / d_alpha_L * (1.0 + c_L * c_L) ** -1.5
    dz_dr = d_L / math.sqrt(1.0 + eps_L * d_L * d_L)
    return float(c2_gamma), float(c1_gamma * slope * dz_dr * dz_dr)


def leader_dt_limit(cfg) -> float:
    """The step limit of a :class:`~flockform.scenario.config.ScenarioConfig` (its gains, shape and integrator).

    Multi-circle scenarios (``[rings]``) use another leader action; for them
    only the damping of the mode counts (k = 0, limit ``2 / c2γ``).

    Parameters
    ----------
    cfg
    """
    g, s = cfg.gains, cfg.shape
    c, k = leader_mode(g.c1_gamma, g.c2_gamma, s.a_L, s.b_L, s.eps_L, s.a_sigma_L, s.d_L)
    if getattr(cfg, "rings", None) is not None:
        k = 0.0
    return euler_dt_limit(c, k, cfg.simulation.integrator)


def stability_warning(cfg) -> str | None:
    """A one-line warning when ``simulation.dt`` exceeds :func:`leader_dt_limit`, else None.

    Parameters
    ----------
    cfg
    """
    limit = leader_dt_limit(cfg)
    dt = cfg.simulation.dt
    if dt < limit:
        return None
    return (
        f"simulation.dt = {dt:g} s is at or above the {cfg.simulation.integrator} stability limit "
        f"{limit:.4g} s of the agent-leader mode (gains.c2_gamma = {cfg.gains.c2_gamma:g}, "
        f"gains.c1_gamma = {cfg.gains.c1_gamma:g}); the run is likely to diverge: lower dt below {limit:.4g} s"
    )
