"""Compiled per-member kernels of the α and γ terms of eq. 4.

Each kernel works on one batch member (arrays of shape ``(N, D)``) and *adds*
its accelerations to ``out``; the batch-parallel loops live in
:mod:`flockform.terms.alpha_numba` and :mod:`flockform.engine.fused`. The formulas are
those of :func:`flockform.terms.control.alpha_law` and
:class:`flockform.terms.control.GammaTerm`, written out as scalars.

Per-member scalar parameters travel as one float vector whose layout is given
by the ``I_*`` indices below (built by :func:`member_coefficients`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import interaction_range
from .control import RADIAL_DELTA_SQ
from ..law import LawOptions
from ..params import BatchParams
from ..potentials import sigma_norm_scalar, sigmoid_offset

__all__ = ["member_coefficients", "alpha_member", "gamma_member", "N_COEFFS"]

# Layout of the per-member coefficient vector.
I_EPS, I_D_ALPHA, I_R_ALPHA, I_R_SQ, I_A, I_B, I_H, I_C1A, I_C2A, I_C_OFF = range(10)
I_EPS_L, I_D_ALPHA_L, I_A_L, I_B_L, I_A_SIGMA_L, I_C_L, I_C1G, I_C2G = range(10, 18)
# Law switches (flockform.law): the α sigmoid's divisor w and the leader sigmoid's divisor.
I_ALPHA_W, I_L_DIV = 18, 19
# Tangential leader damping of the robust law (< 0: the paper's isotropic damping).
I_C2G_T = 20
# Robust α repulsion gain g = d/sqrt(1 + ε d²) (<= 0: eq. 5's σ-gradient).
I_REP_G = 21
N_COEFFS = 22

#: Relative slack on the Euclidean pre-test ``‖q_j − q_i‖² < r²``; the exact
#: cut-off is then the bump's own ``z / r_α > 1`` test, as in eq. 6.
_CUTOFF_SLACK = 1.0 + 1e-9

_RADIAL_DELTA_SQ = RADIAL_DELTA_SQ


def member_coefficients(params: BatchParams, spacing: np.ndarray, d_L: np.ndarray, law: LawOptions = LawOptions()) -> np.ndarray:
    """Per-member scalars of the α and γ terms, shape ``(B, N_COEFFS)``.

    Parameters
    ----------
    params : BatchParams
    spacing : ndarray, shape (B,)
        Desired adjacent distance d (eq. 8); ``d_α = ‖d‖_σ``, ``r = κ d``,
        ``r_α = ‖r‖_σ`` (text below eq. 7).
    d_L : ndarray, shape (B,)
        Desired leader distance; ``d_αL = ‖d_L‖_σ`` with ε_L.
    law : LawOptions
        ``alpha_sigmoid`` sets the α sigmoid's divisor (1, or d for the
        authors); ``leader_sigmoid`` the leader slope ``a_σL / d_αL`` (paper)
        or ``1 / d_L`` (authors).
    """
    r = interaction_range(spacing, params.kappa)
    authors_leader = law.leader_sigmoid == "authors"
    d_alpha_L = sigma_norm_scalar(d_L, params.eps_L)
    cols = {
        I_EPS: params.eps,
        I_D_ALPHA: sigma_norm_scalar(spacing, params.eps),
        I_R_ALPHA: sigma_norm_scalar(r, params.eps),
        I_R_SQ: r * r * _CUTOFF_SLACK,
        I_A: params.a,
        I_B: params.b,
        I_H: params.h,
        I_C1A: params.c1_alpha,
        I_C2A: params.c2_alpha,
        I_C_OFF: sigmoid_offset(params.a, params.b),
        I_EPS_L: params.eps_L,
        I_D_ALPHA_L: d_alpha_L,
        I_A_L: params.a_L,
        I_B_L: params.b_L,
        I_A_SIGMA_L: 1.0 if authors_leader else params.a_sigma_L,
        I_C_L: sigmoid_offset(params.a_L, params.b_L),
        I_C1G: params.c1_gamma,
        I_C2G: params.c2_gamma,
        I_ALPHA_W: spacing if law.alpha_sigmoid == "authors" else 1.0,
        I_L_DIV: d_L if authors_leader else d_alpha_L,
        I_C2G_T: -1.0 if law.c2_gamma_tangential is None else law.c2_gamma_tangential,
        I_REP_G: spacing / np.sqrt(1.0 + params.eps * spacing * spacing) if law.alpha_unit_repulsion else -1.0,
    }
    out = np.empty((params.batch_size, N_COEFFS))
    for k, v in cols.items():
        out[:, k] = v
    return out


@njit(cache=False, nogil=True)
def alpha_member(q, p, sensed, c, out):
    """Add the α term of eq. 4 for one member to ``out``.

    ``u_i += Σ_j c1α φ_α(z_ij) n_ij + c2α a_ij (p_j − p_i)`` over sensed pairs
    within ``r`` (eq. 1), with ``z_ij = ‖q_j − q_i‖_σ``, ``n_ij = (q_j − q_i)/s``,
    ``s = sqrt(1 + ε‖q_j − q_i‖²)`` (eq. 5), ``a_ij = ρ_h(z_ij / r_α)`` (eqs. 5–6)
    and ``φ_α(z) = ρ_h(z / r_α) φ((z − d_α)/w)`` (eq. 5; ``w = 1`` as printed,
    ``w = d`` for the authors' ``model.alpha_sigmoid``). The pair term is
    antisymmetric, so each unordered pair is evaluated once.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    sensed : ndarray of bool, shape (N,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    """
    n, dim = q.shape
    eps = c[I_EPS]
    d_alpha = c[I_D_ALPHA]
    r_alpha = c[I_R_ALPHA]
    r_sq = c[I_R_SQ]
    h = c[I_H]
    apb = c[I_A] + c[I_B]
    amb = c[I_A] - c[I_B]
    c1 = c[I_C1A]
    c2 = c[I_C2A]
    c_off = c[I_C_OFF]
    width = c[I_ALPHA_W]
    rep_g = c[I_REP_G]
    for i in range(n):
        if not sensed[i]:
            continue
        for j in range(i + 1, n):
            if not sensed[j]:
                continue
            sq = 0.0
            for k in range(dim):
                dq = q[j, k] - q[i, k]
                sq += dq * dq
            if sq >= r_sq:
                continue
            s = math.sqrt(1.0 + eps * sq)
            z = (s - 1.0) / eps
            x = z / r_alpha
            if x > 1.0:
                continue
            if x < h:  # ρ_h, eq. 6
                bump = 1.0
            else:
                bump = 0.5 * (1.0 + math.cos(math.pi * (x - h) / (1.0 - h)))
            w = (z - d_alpha) / width + c_off  # φ, eq. 5: ½[(a+b) σ1((z − d_α)/w + c) + (a − b)]
            phi = 0.5 * (apb * (w / math.sqrt(1.0 + w * w)) + amb)
            if phi < 0.0 and rep_g > 0.0:  # robust law: unit-vector repulsion (control.alpha_law)
                c_q = c1 * bump * phi * rep_g / math.sqrt(max(sq, 1e-300))
            else:
                c_q = c1 * bump * phi / s
            c_p = c2 * bump
            for k in range(dim):
                f = c_q * (q[j, k] - q[i, k]) + c_p * (p[j, k] - p[i, k])
                out[i, k] += f
                out[j, k] -= f


@njit(cache=False, nogil=True)
def gamma_member(q, p, q_r, p_r, c, out):
    """Add the γ term of eq. 4 for one member to ``out``.

    ``u_i += −c1γ φ_αL(‖q_i − q_r‖_σ) n_{i,r} − c2γ (p_i − p_r)`` with the σ-norm
    in ε_L, ``n_{i,r} = (q_i − q_r)/sqrt(1 + ε_L‖q_i − q_r‖²)`` (reading 1, docs/readings.md) and
    the single-circle ``φ_αL(z) = φ_L(z − d_αL)`` (eq. 5, Assumptions 1–2), whose
    sigmoid argument is ``slope (z − d_αL)/div + c_L`` with ``slope/div`` equal to
    ``a_σL/d_αL`` (Assumption 2) or the authors' ``1/d_L``.

    Parameters
    ----------
    q, p : ndarray, shape (N, D)
    q_r, p_r : ndarray, shape (D,)
    c : ndarray, shape (N_COEFFS,)
    out : ndarray, shape (N, D), updated in place
    """
    n, dim = q.shape
    eps_L = c[I_EPS_L]
    d_aL = c[I_D_ALPHA_L]
    apb = c[I_A_L] + c[I_B_L]
    amb = c[I_A_L] - c[I_B_L]
    slope = c[I_A_SIGMA_L]
    c_L = c[I_C_L]
    div = c[I_L_DIV]
    c1 = c[I_C1G]
    c2 = c[I_C2G]
    c_t = c[I_C2G_T]
    for i in range(n):
        sq = 0.0
        for k in range(dim):
            rel = q[i, k] - q_r[k]
            sq += rel * rel
        s = math.sqrt(1.0 + eps_L * sq)
        z = (s - 1.0) / eps_L
        w = slope * (z - d_aL) / div + c_L  # φ_L, slope a_σL/d_αL (Assumption 2) or 1/d_L
        action = 0.5 * (apb * (w / math.sqrt(1.0 + w * w)) + amb)
        g = c1 * action / s
        if c_t < 0.0:
            for k in range(dim):
                out[i, k] += -g * (q[i, k] - q_r[k]) - c2 * (p[i, k] - p_r[k])
        else:  # split damping: −c2γ v_rad − c_t v_tan (control.GammaTerm.tangential)
            dot = 0.0
            for k in range(dim):
                dot += (q[i, k] - q_r[k]) * (p[i, k] - p_r[k])
            w_rad = dot / (sq + _RADIAL_DELTA_SQ)
            for k in range(dim):
                v_rad = w_rad * (q[i, k] - q_r[k])
                out[i, k] += -g * (q[i, k] - q_r[k]) - c2 * v_rad - c_t * (p[i, k] - p_r[k] - v_rad)
