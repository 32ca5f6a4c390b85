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

The whole formation
-------------------
:func:`step_matrix`, :func:`spectral_radius` and :func:`largest_stable_dt`
take the full Jacobians of the closed loop instead of one mode: near an
equilibrium eqs. 3–4 are ``δq̈ = J_q δq + J_p δp`` (shape (n, n), n = N·D), and
one step maps ``(δq, δp)`` by

* ``euler``:         ``[[I, dt I], [dt J_q, I + dt J_p]]``;
* ``semi-implicit``: ``[[I + dt² J_q, dt (I + dt J_p)], [dt J_q, I + dt J_p]]``,

which reduce to the single-mode matrices above for ``J_q = −k``, ``J_p = −c``.
The obstacle scenarios check this map at the formed polygon, with the α
coupling included (``flockform.scenario.features.obstacle_checks``): for the
semi-implicit scheme the −1 eigenvalue (a period-2 velocity flip) appears when
``2 c dt + k dt² > 4``, so the damping alone (``c dt < 2``) is not the limit
once the α gradient stiffness adds to it; this is what makes the
``obstacles-moving-leader`` decagon of Table 2 (c1α = 6.6, c2γ = 11.2) flip at
dt = 0.1 (docs/obstacles.md, "Step size").

The α modes of a ring
---------------------
:func:`alpha_ring_mode` is the α counterpart of :func:`leader_mode` for a
formed ring (or polygon) of spacing d whose agents interact only with their
ring neighbours (Assumption 4, eq. 13). Linearised, each α pair at distance d
is a spring of stiffness ``k_pair = c1α ρ_h(‖d‖_σ/‖κd‖_σ) φ'(0) d² / (1 + ε d²)``
along the pair (eq. 4–5 with the paper's α sigmoid: φ_α(‖d‖_σ) = 0, so only the
slope counts) and a velocity coupling of weight ``a_ij = ρ_h(‖d‖_σ/‖κd‖_σ)``.
The Laplacian of a cycle has eigenvalues at most 4, so the stiffest α mode (next
neighbours moving in opposite directions) has ``k ≤ 4 k_pair`` and damping
``c ≥ c_γ + 4 c2α a_ij``, c_γ the leader damping along the ring. Under explicit
Euler it is stable iff ``dt < c / k`` (underdamped, ``c² < 4k``). This is the
mode that makes the robust ring mode of docs/multicircle.md chatter at dt = 0.1.
"""

from __future__ import annotations

import math

import numpy as np

from ..potentials import rho_h, sigma_norm_scalar, sigmoid_offset
from ..errors import InputError

__all__ = ["euler_dt_limit", "leader_mode", "alpha_ring_mode", "leader_dt_limit", "stability_warning", "step_matrix", "spectral_radius", "largest_stable_dt"]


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


def alpha_ring_mode(c1_alpha: float, c2_alpha: float, a: float, b: float, eps: float, h: float, kappa: float, d: float, leader_damping: float) -> tuple[float, float]:
    """Damping c and stiffness k of the stiffest α mode of a formed ring of spacing d (module docstring).

    ``k = 4 c1α ρ_h(‖d‖_σ/‖κd‖_σ) φ'(0) d² / (1 + ε d²)`` with the paper's α
    sigmoid of eq. 5, ``φ'(0) = ½ (a + b) σ1'(c) = ½ (a + b) (1 + c²)^(−3/2)``,
    ``c = |a − b| / sqrt(4ab)``, and ``c = leader_damping + 4 c2α ρ_h(‖d‖_σ/‖κd‖_σ)``
    (the α velocity consensus of eq. 4 weighted by the adjacency a_ij = ρ_h).

    Parameters
    ----------
    c1_alpha, c2_alpha : float
        α gains of eq. 4, > 0.
    a, b, eps, h, kappa : float
        Shape values of eq. 5 (``0 < a <= b``, ``0 < h < 1``, κ > 1).
    d : float
        The ring spacing (eq. 8), > 0.
    leader_damping : float
        Damping of the γ term along the ring (c2γ, or the tangential gain of a
        split damping), >= 0.

    Returns
    -------
    (float, float)
        ``(c, k)``, both for one scalar mode ``x'' = −k x − c x'``.
    """
    vals = (c1_alpha, c2_alpha, a, b, eps, d, leader_damping)
    if not all(math.isfinite(v) for v in vals) or min(c1_alpha, c2_alpha, a, b, eps, d) <= 0 or leader_damping < 0 or not 0 < h < 1 or not kappa > 1:
        raise InputError(f"need positive finite gains, shape values and d, 0 < h < 1, κ > 1 and leader_damping >= 0; got {vals + (h, kappa)}")
    adjacency = float(rho_h(sigma_norm_scalar(d, eps) / sigma_norm_scalar(kappa * d, eps), h))
    c_off = float(sigmoid_offset(a, b))
    slope = 0.5 * (a + b) * (1.0 + c_off * c_off) ** -1.5
    k_pair = c1_alpha * adjacency * slope * d * d / (1.0 + eps * d * d)
    return float(leader_damping + 4.0 * c2_alpha * adjacency), float(4.0 * k_pair)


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


def step_matrix(jac_q: np.ndarray, jac_p: np.ndarray, dt: float, integrator: str) -> np.ndarray:
    """The linearised one-step map of eq. 3 (module docstring).

    Parameters
    ----------
    jac_q, jac_p : ndarray, shape (n, n)
        ``∂u/∂q`` and ``∂u/∂p`` at the equilibrium, n = N·D.
    dt : float
    integrator : {"euler", "semi-implicit"}

    Returns
    -------
    ndarray, shape (2n, 2n)
        Acting on ``(δq, δp)`` stacked.
    """
    jac_q = np.asarray(jac_q, dtype=float)
    jac_p = np.asarray(jac_p, dtype=float)
    n = jac_q.shape[0]
    eye = np.eye(n)
    vel = eye + dt * jac_p
    if integrator == "euler":
        return np.block([[eye, dt * eye], [dt * jac_q, vel]])
    if integrator == "semi-implicit":
        return np.block([[eye + dt * dt * jac_q, dt * vel], [dt * jac_q, vel]])
    raise InputError(f"integrator must be 'euler' or 'semi-implicit'; got {integrator!r}")


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus of a square matrix.

    Parameters
    ----------
    matrix : ndarray, shape (M, M)
        A square matrix.
    """
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def largest_stable_dt(jac_q: np.ndarray, jac_p: np.ndarray, integrator: str, dt_max: float = 1.0, tol: float = 1e-4) -> float:
    """Largest dt in (0, dt_max] with spectral radius <= 1 + 1e-9, by bisection.

    Assumes stability is lost once as dt grows (true for the single modes of
    :func:`euler_dt_limit`). Returns ``dt_max`` if it is stable and 0 if even
    ``tol`` is not.

    Parameters
    ----------
    jac_q, jac_p : ndarray, shape (n, n)
    integrator : {"euler", "semi-implicit"}
    dt_max, tol : float
    """

    def stable(dt: float) -> bool:
        return spectral_radius(step_matrix(jac_q, jac_p, dt, integrator)) <= 1.0 + 1e-9

    if stable(dt_max):
        return float(dt_max)
    lo, hi = 0.0, float(dt_max)
    if not stable(tol):
        return 0.0
    lo = tol
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo
