"""Scalar laws of the flocking model: σ-norm, bump, sigmoid and action functions.

Every function here is a pure, element-wise array function. It accepts NumPy
arrays of any leading shape (or Python scalars) and broadcasts its parameters
against its arguments, so the same law serves a single agent pair, a dense
``(B, N, N)`` pair matrix or a flat neighbour list. How laws are mapped over pairs
lives in :mod:`flockform.pairs`, not here.

Equation numbers are those of Seyed Sajadi & Atrianfar, "Dynamic circular
formation of multi-agent systems with obstacle avoidance and size scaling: a
flocking approach" (the paper), and of Olfati-Saber, "Flocking for multi-agent
dynamic systems", IEEE TAC 51(3), 2006 (OS06).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from .errors import InputError

__all__ = [
    "sigma_norm",
    "sigma_norm_scalar",
    "sigma_gradient",
    "sigma1",
    "rho_h",
    "sigmoid_offset",
    "phi",
    "phi_alpha",
    "phi_L",
    "phi_alpha_L",
    "phi_beta",
    "psi_alpha",
    "psi_alpha_L",
]

FloatArray = NDArray[np.float64]


def _check_open_unit(name: str, value: ArrayLike) -> None:
    v = np.asarray(value, dtype=float)
    if not np.all((v > 0.0) & (v < 1.0)):
        raise InputError(f"{name} must lie in the open interval (0, 1); got {value!r}")


def _check_positive(name: str, value: ArrayLike) -> None:
    v = np.asarray(value, dtype=float)
    if not np.all(v > 0.0):
        raise InputError(f"{name} must be > 0; got {value!r}")


def _check_ordered(lo_name: str, lo: ArrayLike, hi_name: str, hi: ArrayLike) -> None:
    _check_positive(lo_name, lo)
    if not np.all(np.asarray(lo, dtype=float) <= np.asarray(hi, dtype=float)):
        raise InputError(f"{lo_name} and {hi_name} must satisfy 0 < {lo_name} <= {hi_name} (eq. 5); got {lo!r}, {hi!r}")


def sigma_norm(z: ArrayLike, eps: ArrayLike) -> FloatArray:
    """σ-norm of vectors, eq. 5 (last line): ``(sqrt(1 + ε‖z‖²) − 1) / ε``.

    Parameters
    ----------
    z : array_like, shape (..., D)
        Vectors; the norm is taken over the last axis.
    eps : float or array_like broadcastable to ``z.shape[:-1]``
        ε in (0, 1).

    Returns
    -------
    ndarray, shape (...)
        Non-negative σ-norms. Unlike the Euclidean norm, this map is smooth at
        ``z = 0``: its gradient there is zero (see :func:`sigma_gradient`).
    """
    z = np.asarray(z, dtype=float)
    if z.ndim == 0:
        raise InputError("z must have a trailing vector axis of shape (..., D)")
    sq = np.einsum("...d,...d->...", z, z)
    return sigma_norm_scalar(np.sqrt(sq), eps)


def sigma_norm_scalar(distance: ArrayLike, eps: ArrayLike) -> FloatArray:
    """σ-norm of a Euclidean length, eq. 5: ``(sqrt(1 + ε s²) − 1) / ε``.

    Used for the derived parameters ``d_α = ‖d‖_σ``, ``r_α = ‖r‖_σ``,
    ``d_αL = ‖d_L‖_σ`` (the paper, text below eq. 6).

    Parameters
    ----------
    distance : array_like, shape (...)
        Euclidean lengths ``s ≥ 0``.
    eps : float or array_like, broadcastable
        ε in (0, 1).

    Returns
    -------
    ndarray, shape (...)
    """
    s = np.asarray(distance, dtype=float)
    _check_positive("eps", eps)
    eps = np.asarray(eps, dtype=float)
    return (np.sqrt(1.0 + eps * s * s) - 1.0) / eps


def sigma_gradient(z: ArrayLike, eps: ArrayLike) -> FloatArray:
    """Gradient of the σ-norm, the vector ``n_ij`` of eq. 5: ``z / sqrt(1 + ε‖z‖²)``.

    With ``z = q_j − q_i`` this is ``n_ij`` (eq. 5); with ``z = q_i − q_r`` and
    ``ε = ε_L`` it is the leader direction ``n_{i,r}`` of eq. 4 (reading 1, docs/readings.md: it
    points from the leader to the agent).

    Parameters
    ----------
    z : array_like, shape (..., D)
    eps : float or array_like broadcastable to ``z.shape[:-1]``

    Returns
    -------
    ndarray, shape (..., D)
    """
    z = np.asarray(z, dtype=float)
    if z.ndim == 0:
        raise InputError("z must have a trailing vector axis of shape (..., D)")
    _check_positive("eps", eps)
    eps = np.asarray(eps, dtype=float)
    sq = np.einsum("...d,...d->...", z, z)
    return z / np.sqrt(1.0 + eps * sq)[..., None]


def sigma1(z: ArrayLike) -> FloatArray:
    """Uneven sigmoid ``σ1(z) = z / sqrt(1 + z²)``, eq. 5.

    Parameters
    ----------
    z : array_like, shape (...)

    Returns
    -------
    ndarray, shape (...), values in (−1, 1)
    """
    z = np.asarray(z, dtype=float)
    return z / np.sqrt(1.0 + z * z)


def rho_h(z: ArrayLike, h: ArrayLike) -> FloatArray:
    """Bump function ρ_h, eq. 6.

    ``1`` on ``[0, h)``, ``½[1 + cos(π (z − h)/(1 − h))]`` on ``[h, 1]`` and ``0``
    otherwise (including ``z < 0``, as in OS06 eq. 10). It is C¹ on
    ``[0, ∞)``: continuous with a continuous first derivative at ``z = h`` and
    ``z = 1``.

    Parameters
    ----------
    z : array_like, shape (...)
    h : float or array_like broadcastable to ``z``, in (0, 1)

    Returns
    -------
    ndarray, shape (...), values in [0, 1]
    """
    z = np.asarray(z, dtype=float)
    _check_open_unit("h", h)
    h = np.asarray(h, dtype=float)
    ramp = 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h)))
    out = np.where(z < h, 1.0, np.where(z <= 1.0, ramp, 0.0))
    return np.where(z < 0.0, 0.0, out)


def sigmoid_offset(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Offset ``c = |a − b| / sqrt(4ab)`` of eq. 5, which makes ``φ(0) = 0``.

    Parameters
    ----------
    a, b : float or array_like, broadcastable, ``0 < a ≤ b``

    Returns
    -------
    ndarray, shape of ``a`` and ``b`` broadcast together
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.abs(a - b) / np.sqrt(4.0 * a * b)


def phi(z: ArrayLike, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Uneven sigmoidal action ``φ(z) = ½[(a+b) σ1(z + c) + (a − b)]``, eq. 5.

    With ``0 < a ≤ b`` and ``c`` from :func:`sigmoid_offset`, ``φ(0) = 0``,
    ``φ → −b`` as ``z → −∞`` (repulsion) and ``φ → a`` as ``z → ∞``
    (attraction), so ``a ≤ b`` makes repulsion at least as strong.

    Parameters
    ----------
    z : array_like, shape (...)
    a, b : float or array_like, broadcastable, ``0 < a ≤ b``

    Returns
    -------
    ndarray, shape (...)
    """
    _check_ordered("a", a, "b", b)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c = sigmoid_offset(a, b)
    return 0.5 * ((a + b) * sigma1(np.asarray(z, dtype=float) + c) + (a - b))


def phi_alpha(z: ArrayLike, d_alpha: ArrayLike, r_alpha: ArrayLike, a: ArrayLike, b: ArrayLike, h: ArrayLike) -> FloatArray:
    """Agent–agent action ``φ_α(z) = ρ_h(z / r_α) φ(z − d_α)``, eq. 5.

    Parameters
    ----------
    z : array_like, shape (...)
        σ-norm distance ``‖q_j − q_i‖_σ``.
    d_alpha, r_alpha : float or array_like, broadcastable
        ``d_α = ‖d‖_σ`` and ``r_α = ‖r‖_σ`` with ``r = κ d``.
    a, b : float or array_like
        Sigmoid parameters, ``0 < a ≤ b``.
    h : float or array_like
        Bump parameter in (0, 1).

    Returns
    -------
    ndarray, shape (...)
        Zero for ``z ≥ r_α`` (the cut-off), zero at ``z = d_α``.
    """
    z = np.asarray(z, dtype=float)
    _check_positive("r_alpha", r_alpha)
    return rho_h(z / np.asarray(r_alpha, dtype=float), h) * phi(z - d_alpha, a, b)


def phi_L(z: ArrayLike, a_L: ArrayLike, b_L: ArrayLike, d_alpha_L: ArrayLike, a_sigma_L: ArrayLike = 1.0) -> FloatArray:
    """Leader sigmoid ``φ_L``, eq. 5 with the slope of Assumption 2.

    ``φ_L(z) = ½[(a_L + b_L) σ1(a_σL z / d_αL + c_L) + (a_L − b_L)]`` with
    ``c_L = |a_L − b_L| / sqrt(4 a_L b_L)``. Assumption 2 rescales the sigmoid's
    argument by ``a_σL / d_αL`` so that the slope is nearly the same for every
    ``d_L``; ``a_σL = 1`` in the paper (reading 4, docs/readings.md).

    Parameters
    ----------
    z : array_like, shape (...)
        The shifted argument ``‖q_i − q_r‖_σ − d_αL``.
    a_L, b_L : float or array_like, ``0 < a_L ≤ b_L``
    d_alpha_L : float or array_like, ``‖d_L‖_σ`` (with ε_L)
    a_sigma_L : float or array_like, > 0

    Returns
    -------
    ndarray, shape (...)
    """
    _check_ordered("a_L", a_L, "b_L", b_L)
    _check_positive("d_alpha_L", d_alpha_L)
    _check_positive("a_sigma_L", a_sigma_L)
    a_L = np.asarray(a_L, dtype=float)
    b_L = np.asarray(b_L, dtype=float)
    c_L = sigmoid_offset(a_L, b_L)
    arg = np.asarray(a_sigma_L, dtype=float) * np.asarray(z, dtype=float) / np.asarray(d_alpha_L, dtype=float) + c_L
    return 0.5 * ((a_L + b_L) * sigma1(arg) + (a_L - b_L))


def phi_alpha_L(z: ArrayLike, d_alpha_L: ArrayLike, a_L: ArrayLike, b_L: ArrayLike, a_sigma_L: ArrayLike = 1.0) -> FloatArray:
    """Single-circle leader action without cut-off, eq. 5 with Assumptions 1–2.

    ``φ_αL(z) = φ_L(z − d_αL)``: Assumption 1 removes the factor
    ``ρ_h(z / r_αL)`` for the single circle, so the leader is felt at any range.

    Parameters
    ----------
    z : array_like, shape (...)
        ``‖q_i − q_r‖_σ`` computed with ε_L.
    d_alpha_L : float or array_like
        ``‖d_L‖_σ`` with ε_L.
    a_L, b_L, a_sigma_L : float or array_like

    Returns
    -------
    ndarray, shape (...)
        Negative inside the ring (repulsion from the leader), positive outside.
    """
    return phi_L(np.asarray(z, dtype=float) - d_alpha_L, a_L, b_L, d_alpha_L, a_sigma_L)


def phi_beta(z: ArrayLike, d_beta: ArrayLike, h: ArrayLike) -> FloatArray:
    """Agent–obstacle repulsive action ``φ_β(z) = ρ_h(z/d_β)(σ1(z − d_β) − 1)``, eq. 5 (OS06 eq. 37).

    Parameters
    ----------
    z : array_like, shape (...)
        ``‖q̂_{i,k} − q_i‖_σ``.
    d_beta : float or array_like
        ``d_β = ‖d′‖_σ``.
    h : float or array_like
        Bump parameter of the β interaction, in (0, 1).

    Returns
    -------
    ndarray, shape (...), values ≤ 0 (pure repulsion), zero for ``z ≥ d_β``.
    """
    z = np.asarray(z, dtype=float)
    _check_positive("d_beta", d_beta)
    return rho_h(z / np.asarray(d_beta, dtype=float), h) * (sigma1(z - d_beta) - 1.0)


# Gauss–Legendre nodes for the potentials: the integrands are smooth on each
# piece between the bump's break points, so a fixed rule is exact to round-off.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(48)


def _integrate_pieces(f, lo: FloatArray, hi: FloatArray, breaks: list[FloatArray]) -> FloatArray:
    """∫_lo^hi f(s) ds, split at the given break points; all arrays broadcast."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    sign = np.where(hi >= lo, 1.0, -1.0)
    left, right = np.minimum(lo, hi), np.maximum(lo, hi)
    points = [left] + [np.clip(bp, left, right) for bp in breaks] + [right]
    points = np.sort(np.stack(np.broadcast_arrays(*points)), axis=0)
    total = np.zeros(left.shape)
    for k in range(points.shape[0] - 1):
        x0, x1 = points[k], points[k + 1]
        half = 0.5 * (x1 - x0)
        mid = 0.5 * (x1 + x0)
        s = mid[..., None] + half[..., None] * _GL_NODES
        total = total + half * np.sum(_GL_WEIGHTS * f(s), axis=-1)
    return sign * total


def psi_alpha(z: ArrayLike, d_alpha: ArrayLike, r_alpha: ArrayLike, a: ArrayLike, b: ArrayLike, h: ArrayLike) -> FloatArray:
    """Pairwise potential ``ψ_α(z) = ∫_{d_α}^{z} φ_α(s) ds``, eq. 7.

    Evaluated by Gauss–Legendre quadrature split at the bump's break points
    ``h r_α`` and ``r_α``, which is exact to round-off for these smooth pieces.
    ``ψ_α(d_α) = 0`` is its minimum; it is constant for ``z ≥ r_α``.

    Parameters
    ----------
    z : array_like, shape (...)
    d_alpha, r_alpha, a, b, h : float (scalars only)

    Returns
    -------
    ndarray, shape (...)
    """
    for name, v in (("d_alpha", d_alpha), ("r_alpha", r_alpha), ("a", a), ("b", b), ("h", h)):
        if np.ndim(v) != 0:
            raise InputError(f"{name} must be a scalar for psi_alpha; got shape {np.shape(v)}")
    z = np.asarray(z, dtype=float)

    def integrand(s: FloatArray) -> FloatArray:
        return phi_alpha(s, d_alpha, r_alpha, a, b, h)

    return _integrate_pieces(integrand, np.full(z.shape, float(d_alpha)), z, [np.asarray(h * r_alpha), np.asarray(r_alpha)])


def psi_alpha_L(z: ArrayLike, d_alpha_L: float, a_L: float, b_L: float, a_sigma_L: float = 1.0) -> FloatArray:
    """Leader potential ``ψ_αL(z) = ∫_{d_αL}^{z} φ_αL(s) ds`` (eq. 7 applied to φ_αL).

    Closed form: with ``k = a_σL / d_αL`` and ``c_L`` as in :func:`phi_L`,
    ``ψ_αL(z) = ½[(a_L + b_L)(sqrt(1 + (k(z − d_αL) + c_L)²) − sqrt(1 + c_L²)) / k
    + (a_L − b_L)(z − d_αL)]``.

    Parameters
    ----------
    z : array_like, shape (...)
    d_alpha_L, a_L, b_L, a_sigma_L : float or array_like, broadcastable

    Returns
    -------
    ndarray, shape (...), minimum 0 at ``z = d_αL``.
    """
    z = np.asarray(z, dtype=float)
    _check_ordered("a_L", a_L, "b_L", b_L)
    _check_positive("d_alpha_L", d_alpha_L)
    _check_positive("a_sigma_L", a_sigma_L)
    a_L = np.asarray(a_L, dtype=float)
    b_L = np.asarray(b_L, dtype=float)
    k = np.asarray(a_sigma_L, dtype=float) / np.asarray(d_alpha_L, dtype=float)
    c_L = sigmoid_offset(a_L, b_L)
    u = z - d_alpha_L
    return 0.5 * ((a_L + b_L) * (np.sqrt(1.0 + (k * u + c_L) ** 2) - np.sqrt(1.0 + c_L**2)) / k + (a_L - b_L) * u)
