"""Leader action functions of the multi-circle formation: eq. 9 (piecewise) and eq. 10 (switching).

Both are plain functions of the σ-norm leader distance ``z`` (and, for eq. 10,
of time ``t``); :class:`PiecewiseAction` and :class:`SwitchingAction` wrap them
as :class:`~flockform.terms.control.LeaderAction` objects that the γ term calls.

Readings taken (docs/multicircle.md):

* the "φ" of eqs. 9–10 is the leader sigmoid φ_L of eq. 5 with the slope of
  Assumption 2, taken per ring: ``φ_L(z − d_αLi)`` with argument scale
  ``a_σL / d_αLi``. This is why "the action function amplitude for long
  distances decreases" (text below Fig. 4) and is compensated by growing
  amplitudes a_1 < a_2 < a_3;
* the bump of ring i is ``ρ_h(z / r_αLi)`` with its own parameter h_L
  (eq. 5 lists 0 < h_L < 1 but gives no value);
* ``d_αLi = ‖d_Li‖_σ`` and ``r_αLi = ‖r_Li‖_σ`` with ε_L, as for the single
  circle (text below eq. 6);
* in eq. 10, k rings are on for ``(k−1) ts < t ≤ k ts`` and all n for
  ``t > (n−1) ts``. The paper writes the last interval as ``n ts < t``, which
  would leave ``((n−1) ts, n ts]`` undefined.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .control import StepContext
from ..potentials import _integrate_pieces, phi, phi_L, rho_h, sigma_norm_scalar

__all__ = [
    "SIGMOIDS",
    "Sigmoid",
    "phi_alpha_L_piecewise",
    "psi_alpha_L_piecewise",
    "active_ring_count",
    "phi_alpha_L_switching",
    "PiecewiseAction",
    "SwitchingAction",
]

FloatArray = NDArray[np.float64]

#: Readings of the "φ" in eqs. 9–10: the leader sigmoid φ_L with Assumption 2's
#: slope ``a_σL / d_αLi`` (default), or the unit-slope φ of eq. 5.
SIGMOIDS: tuple[str, ...] = ("phi_L", "phi")
Sigmoid = Literal[SIGMOIDS]


def _ring_terms(z, d_alpha_L, r_alpha_L, amplitudes, a_L, b_L, a_sigma_L, h_L, sigmoid):
    """Values of every ring's piece at ``z``, shape ``z.shape + (n,)``, and the piece index, shape ``z.shape``."""
    z = np.asarray(z, dtype=float)
    zk = z[..., None]
    d_alpha_L = np.asarray(d_alpha_L, dtype=float)
    r_alpha_L = np.asarray(r_alpha_L, dtype=float)
    amp = np.asarray(amplitudes, dtype=float)
    n = d_alpha_L.shape[-1]
    if r_alpha_L.shape[-1] != n - 1 or amp.shape[-1] != n - 1:
        raise InputError(f"need n − 1 = {n - 1} cut-offs and amplitudes for {n} rings; got {r_alpha_L.shape[-1]} and {amp.shape[-1]}")
    if sigmoid == "phi_L":
        sig = phi_L(zk - d_alpha_L, a_L, b_L, d_alpha_L, a_sigma_L)  # φ_L(z − d_αLi), Assumption 2 per ring
    elif sigmoid == "phi":
        sig = phi(zk - d_alpha_L, a_L, b_L)  # φ(z − d_αLi) of eq. 5, unit slope
    else:
        raise InputError(f"sigmoid must be one of {SIGMOIDS}; got {sigmoid!r}")
    bump = rho_h(zk / r_alpha_L, h_L)
    inner = amp * bump * sig[..., : n - 1]
    values = np.concatenate([inner, sig[..., n - 1 :]], axis=-1)
    piece = np.sum(zk > r_alpha_L, axis=-1)
    return values, piece


def phi_alpha_L_piecewise(
    z: ArrayLike,
    d_alpha_L: ArrayLike,
    r_alpha_L: ArrayLike,
    amplitudes: ArrayLike,
    a_L: ArrayLike,
    b_L: ArrayLike,
    a_sigma_L: ArrayLike = 1.0,
    h_L: ArrayLike = 0.2,
    sigmoid: str = "phi_L",
) -> FloatArray:
    """Piecewise leader action of eq. 9.

    ``φ_αL(z) = a_i ρ_h(z / r_αLi) φ_L(z − d_αLi)`` on the i-th piece
    ``r_αL(i−1) < z ≤ r_αLi`` (with ``r_αL0 = −∞``), i = 1 … n−1, and
    ``φ_L(z − d_αLn)`` (no cut-off, no amplitude) for ``z > r_αL(n−1)``.

    Each piece is continuous on its interval and equals 0 at its ring
    ``z = d_αLi``; ρ_h takes each inner piece to 0 at its own cut-off from
    the left, and the next piece starts there with the repulsive value
    ``a_(i+1) ρ_h(r_αLi / r_αL(i+1)) φ_L(r_αLi − d_αL(i+1)) < 0``: the jump
    that sends extra agents to the next ring.

    Parameters
    ----------
    z : array_like, shape (...)
        σ-norm leader distances ``‖q_i − q_r‖_σ`` (ε_L).
    d_alpha_L : array_like, shape (..., n) broadcastable against ``z[..., None]``
        ``‖d_Li‖_σ`` of the n rings, increasing.
    r_alpha_L : array_like, shape (..., n − 1)
        ``‖r_Li‖_σ``, the cut-offs of the inner rings, increasing, with
        ``d_αLi < r_αLi < d_αL(i+1)``.
    amplitudes : array_like, shape (..., n − 1)
        a_1 … a_(n−1).
    a_L, b_L, a_sigma_L : array_like, broadcastable against ``z[..., None]``
        Leader sigmoid parameters (eq. 5, Assumption 2); a ring axis is
        allowed. The ``"phi"`` reading uses ``a_L``, ``b_L`` as the levels
        a, b of eq. 5's φ and ignores ``a_sigma_L``.
    h_L : float or array_like broadcastable against ``z[..., None]``
        Bump parameter of the ring cut-offs, in (0, 1).
    sigmoid : {"phi_L", "phi"}
        ``phi_L``: ``φ_L(z − d_αLi)`` with slope ``a_σL / d_αLi`` (Assumption 2);
        ``phi``: ``φ(z − d_αLi)`` of eq. 5 with levels a_L, b_L and unit slope
        (a_σL unused).

    Returns
    -------
    ndarray, shape (...)
    """
    values, piece = _ring_terms(z, d_alpha_L, r_alpha_L, amplitudes, a_L, b_L, a_sigma_L, h_L, sigmoid)
    return np.take_along_axis(values, piece[..., None], axis=-1)[..., 0]


def psi_alpha_L_piecewise(
    z: ArrayLike,
    d_alpha_L: Sequence[float],
    r_alpha_L: Sequence[float],
    amplitudes: Sequence[float],
    a_L: float,
    b_L: float,
    a_sigma_L: float = 1.0,
    h_L: float = 0.2,
    sigmoid: str = "phi_L",
) -> FloatArray:
    """Leader potential ``ψ_αL(z) = ∫_{d_αL1}^{z} φ_αL(s) ds`` of the eq. 9 action (eq. 7), Fig. 4b.

    Gauss–Legendre quadrature split at the cut-offs and the bump break points
    ``h_L r_αLi``, exact to round-off on the smooth pieces.

    Parameters
    ----------
    z : array_like, shape (...)
    d_alpha_L : sequence of float, shape (n,)
    r_alpha_L, amplitudes : sequence of float, shape (n − 1,)
    a_L, b_L, a_sigma_L, h_L : float
    sigmoid : {"phi_L", "phi"}

    Returns
    -------
    ndarray, shape (...)
    """
    d_alpha_L = np.asarray(d_alpha_L, dtype=float)
    r_alpha_L = np.asarray(r_alpha_L, dtype=float)
    if d_alpha_L.ndim != 1 or r_alpha_L.ndim != 1:
        raise InputError("psi_alpha_L_piecewise takes one ring set: d_alpha_L of shape (n,), r_alpha_L of shape (n − 1,)")
    z = np.asarray(z, dtype=float)

    def integrand(s: FloatArray) -> FloatArray:
        return phi_alpha_L_piecewise(s, d_alpha_L, r_alpha_L, amplitudes, a_L, b_L, a_sigma_L, h_L, sigmoid)

    breaks = [np.asarray(v) for v in (*r_alpha_L, *(h_L * r_alpha_L))]
    return _integrate_pieces(integrand, np.full(z.shape, d_alpha_L[0]), z, breaks)


def active_ring_count(t: float, n_rings: int, switch_time: float) -> int:
    """Number of rings switched on at time ``t`` by eq. 10.

    ``k`` for ``(k−1) ts < t ≤ k ts`` (k = 1 … n−1, the first interval closed
    at 0) and ``n`` for ``t > (n−1) ts``. A slack of 1e-9 ts keeps the
    boundaries on the step grid ``t = k dt`` exact.

    Parameters
    ----------
    t : float
    n_rings : int
    switch_time : float
    """
    if switch_time <= 0:
        raise InputError(f"switch_time must be > 0; got {switch_time!r}")
    k = math.ceil(t / switch_time - 1e-9)
    return int(min(n_rings, max(1, k)))


def phi_alpha_L_switching(
    z: ArrayLike,
    t: float,
    switch_time: float,
    d_alpha_L: ArrayLike,
    r_alpha_L: ArrayLike,
    amplitudes: ArrayLike,
    a_L: ArrayLike,
    b_L: ArrayLike,
    a_sigma_L: ArrayLike = 1.0,
    h_L: ArrayLike = 0.2,
    sigmoid: str = "phi_L",
) -> FloatArray:
    """Switching leader action of eq. 10: eq. 9 restricted to the first k rings.

    With ``k = active_ring_count(t, n, ts)``, this is eq. 9 for rings 1 … k,
    whose last ring k has no cut-off: for ``0 ≤ t ≤ ts`` every agent is drawn
    to ring 1 by ``φ_L(z − d_αL1)``; for ``ts < t ≤ 2 ts`` ring 1 gets its
    cut-off and ring 2 takes the rest; and so on, inside out.

    Parameters
    ----------
    z : array_like, shape (...)
    t : float
        Time in s.
    switch_time : float
        ts > 0 in s.
    d_alpha_L, r_alpha_L, amplitudes, a_L, b_L, a_sigma_L, h_L, sigmoid
        As in :func:`phi_alpha_L_piecewise`, for all n rings.

    Returns
    -------
    ndarray, shape (...)
    """
    d_alpha_L = np.asarray(d_alpha_L, dtype=float)
    k = active_ring_count(t, d_alpha_L.shape[-1], switch_time)
    return phi_alpha_L_piecewise(
        z,
        d_alpha_L[..., :k],
        np.asarray(r_alpha_L, dtype=float)[..., : k - 1],
        np.asarray(amplitudes, dtype=float)[..., : k - 1],
        a_L,
        b_L,
        a_sigma_L,
        h_L,
        sigmoid,
    )


def _ring_vector(name: str, values: Sequence[float], length: int | None = None) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or (length is not None and v.shape[0] != length):
        want = f"shape ({length},)" if length is not None else "a 1-D sequence"
        raise InputError(f"{name} must be {want}; got shape {v.shape}")
    if not np.all(np.isfinite(v) & (v > 0)):
        raise InputError(f"{name} must be finite and > 0; got {values!r}")
    return v


@dataclass(frozen=True)
class PiecewiseAction:
    """Eq. 9 as a :class:`~flockform.terms.control.LeaderAction` (the same rings for every batch member).

    Attributes
    ----------
    radii : ndarray, shape (n,)
        Ring radii d_Li (Euclidean), increasing.
    cutoffs : ndarray, shape (n − 1,)
        Cut-offs r_Li (Euclidean) of rings 1 … n−1, with ``d_Li < r_Li < d_L(i+1)``.
    amplitudes : ndarray, shape (n − 1,)
        a_1 … a_(n−1).
    h_L : float
        Bump parameter in (0, 1).
    sigmoid : {"phi_L", "phi"}
        Reading of eq. 9's φ (:data:`SIGMOIDS`).

    Notes
    -----
    ``d_αLi`` and ``r_αLi`` are the σ-norms of radii and cut-offs with each
    member's ε_L. The sigmoid levels are the member's a_L, b_L (and slope
    a_σL) for ``phi_L``, and its a, b for ``phi``.
    """

    radii: np.ndarray
    cutoffs: np.ndarray
    amplitudes: np.ndarray
    h_L: float = 0.2
    sigmoid: str = "phi_L"

    def __post_init__(self) -> None:
        radii = _ring_vector("radii", self.radii)
        n = radii.shape[0]
        if n < 2:
            raise InputError(f"a multi-circle action needs at least 2 rings; got {n}")
        cutoffs = _ring_vector("cutoffs", self.cutoffs, n - 1)
        amplitudes = _ring_vector("amplitudes", self.amplitudes, n - 1)
        if np.any(np.diff(radii) <= 0):
            raise InputError(f"radii must increase; got {radii}")
        if np.any(cutoffs <= radii[:-1]) or np.any(cutoffs >= radii[1:]):
            raise InputError(f"each cut-off r_Li must satisfy d_Li < r_Li < d_L(i+1); got radii {radii}, cut-offs {cutoffs}")
        if not 0.0 < float(self.h_L) < 1.0:
            raise InputError(f"h_L must lie in (0, 1); got {self.h_L!r}")
        if self.sigmoid not in SIGMOIDS:
            raise InputError(f"sigmoid must be one of {SIGMOIDS}; got {self.sigmoid!r}")
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "cutoffs", cutoffs)
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "h_L", float(self.h_L))

    @property
    def n_rings(self) -> int:
        """Number of rings n."""
        return int(self.radii.shape[0])

    def _arguments(self, ctx: StepContext) -> dict:
        """Keyword arguments of the pure functions for this step, ring axis last: (B, 1, n)."""
        prm = ctx.params
        eps_L = prm.eps_L[:, None]
        levels = (prm.a_L, prm.b_L) if self.sigmoid == "phi_L" else (prm.a, prm.b)
        return {
            "d_alpha_L": sigma_norm_scalar(self.radii[None, :], eps_L)[:, None, :],
            "r_alpha_L": sigma_norm_scalar(self.cutoffs[None, :], eps_L)[:, None, :],
            "amplitudes": self.amplitudes,
            "a_L": levels[0][:, None, None],
            "b_L": levels[1][:, None, None],
            "a_sigma_L": prm.a_sigma_L[:, None, None],
            "h_L": self.h_L,
            "sigmoid": self.sigmoid,
        }

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray:
        return phi_alpha_L_piecewise(z, **self._arguments(ctx))


@dataclass(frozen=True)
class SwitchingAction(PiecewiseAction):
    """Eq. 10 as a :class:`~flockform.terms.control.LeaderAction`: rings switched on inside out every ``switch_time`` s."""

    switch_time: float = 11.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (np.isfinite(self.switch_time) and self.switch_time > 0):
            raise InputError(f"switch_time must be > 0; got {self.switch_time!r}")

    def active_rings(self, t: float) -> int:
        """Rings switched on at time ``t`` (:func:`active_ring_count`)."""
        return active_ring_count(t, self.n_rings, self.switch_time)

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray:
        return phi_alpha_L_switching(z, t, self.switch_time, **self._arguments(ctx))
