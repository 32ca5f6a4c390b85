"""Leader actions for rings beyond eqs. 9–10: the authors' fixed piecewise action and the ranked-ring action.

Two :class:`~flockform.control.LeaderAction` objects live here.

* :class:`AuthorsPiecewiseAction`, the leader action of the authors' published
  multi-circle script. It is eq. 9 without the bump ρ_h and without the
  amplitudes a_i, and every ring shares one slope ``1 / d_L1`` (Euclidean d_L1)
  in place of Assumption 2's per-ring ``a_σL / d_αLi``. The script never
  switches (no eq. 10).
* :class:`RankedRingAction`, the γ action of the robust ring mode
  (``model.law = "robust"``). Every agent is drawn to its *own* target ring by
  ``φ_L(z − d_αL,k)`` with no cut-off and no bump, where k is the ring of the
  agent's rank in leader distance (:func:`rank_rings`). The closest N_1 agents
  target ring 1, the next N_2 ring 2, and so on.

Both read the σ-norm leader distance ``z = ‖q_i − q_r‖_σ`` (ε_L) as eq. 9 does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..potentials import phi_L, sigma_norm_scalar
from .control import StepContext

__all__ = [
    "SLOPES",
    "phi_authors_piecewise",
    "AuthorsPiecewiseAction",
    "rank_rings",
    "RankedRingAction",
]

FloatArray = NDArray[np.float64]

#: Slope of each ring's sigmoid: ``"shared"`` is ``a_σL / d_αL1`` for every
#: ring, ``"own"`` is Assumption 2's ``a_σL / d_αLk`` for ring k.
SLOPES: tuple[str, ...] = ("shared", "own")


def phi_authors_piecewise(z: ArrayLike, d_alpha_L: ArrayLike, r_alpha_L: ArrayLike, a_L: ArrayLike, b_L: ArrayLike, slope_length: ArrayLike) -> FloatArray:
    """The authors' multi-circle leader action: eq. 9 with no bump, no amplitudes and one shared slope.

    ``φ_L(z − d_αLi)`` with argument scale ``1 / slope_length`` on piece i,
    ``r_αL(i−1) < z ≤ r_αLi`` (``r_αL0 = −∞``), and on the last piece
    ``z > r_αL(n−1)``. Each piece is 0 at its own ring and jumps at every
    cut-off from ``φ_L(r_αLi − d_αLi) > 0`` (attraction back to ring i) to
    ``φ_L(r_αLi − d_αL(i+1)) < 0`` (repulsion out to ring i+1).

    Parameters
    ----------
    z : array_like, shape (...)
        σ-norm leader distances (ε_L).
    d_alpha_L : array_like, shape (..., n)
        σ-norms of the ring radii, increasing.
    r_alpha_L : array_like, shape (..., n − 1)
        σ-norms of the cut-offs.
    a_L, b_L : array_like, broadcastable against ``z[..., None]``
        Sigmoid levels (eq. 5).
    slope_length : array_like, shape (..., n) or broadcastable
        The length that divides ring i's sigmoid argument: Euclidean d_L1
        for every ring in the authors' script.

    Returns
    -------
    ndarray, shape (...)
    """
    z = np.asarray(z, dtype=float)
    zk = z[..., None]
    d_alpha_L = np.asarray(d_alpha_L, dtype=float)
    piece = np.sum(zk > np.asarray(r_alpha_L, dtype=float), axis=-1)
    n = d_alpha_L.shape[-1]
    d_own = np.take_along_axis(np.broadcast_to(d_alpha_L, z.shape + (n,)), piece[..., None], axis=-1)
    length = np.take_along_axis(np.broadcast_to(np.asarray(slope_length, dtype=float), z.shape + (n,)), piece[..., None], axis=-1)
    return phi_L(zk - d_own, a_L, b_L, length, 1.0)[..., 0]


@dataclass(frozen=True)
class AuthorsPiecewiseAction:
    """The authors' fixed piecewise action (:func:`phi_authors_piecewise`) as a LeaderAction.

    Attributes
    ----------
    radii : ndarray, shape (n,)
        Ring radii d_Li (Euclidean), increasing.
    cutoffs : ndarray, shape (n − 1,)
        Euclidean cut-offs with ``d_Li < r_Li < d_L(i+1)``: the authors'
        ``d_Li + d_L1`` or eq. 12's.
    slope : {"shared", "own"}
        Slope length d_L1 for every ring (the authors'), or d_Li for ring i
        (to measure what the shared slope does).

    Notes
    -----
    The levels are the member's a_L, b_L; the slope is not scaled by a_σL
    (the script has none).
    """

    radii: np.ndarray
    cutoffs: np.ndarray
    slope: Literal["shared", "own"] = "shared"

    def __post_init__(self) -> None:
        radii = np.asarray(self.radii, dtype=float)
        cutoffs = np.asarray(self.cutoffs, dtype=float)
        if radii.ndim != 1 or radii.shape[0] < 2 or cutoffs.shape != (radii.shape[0] - 1,):
            raise InputError(f"need n >= 2 radii and n − 1 cut-offs; got shapes {radii.shape} and {cutoffs.shape}")
        if np.any(np.diff(radii) <= 0) or np.any(cutoffs <= radii[:-1]) or np.any(cutoffs >= radii[1:]):
            raise InputError(f"need increasing radii and d_Li < r_Li < d_L(i+1); got radii {radii}, cut-offs {cutoffs}")
        if self.slope not in SLOPES:
            raise InputError(f"slope must be one of {SLOPES}; got {self.slope!r}")
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "cutoffs", cutoffs)

    @property
    def n_rings(self) -> int:
        """Number of rings n."""
        return int(self.radii.shape[0])

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray:
        prm = ctx.params
        eps_L = prm.eps_L[:, None]
        return phi_authors_piecewise(
            z,
            sigma_norm_scalar(self.radii[None, :], eps_L)[:, None, :],
            sigma_norm_scalar(self.cutoffs[None, :], eps_L)[:, None, :],
            prm.a_L[:, None, None],
            prm.b_L[:, None, None],
            self.radii[0] if self.slope == "shared" else self.radii,
        )


def rank_rings(dist: ArrayLike, alive: ArrayLike, counts: ArrayLike) -> np.ndarray:
    """Target ring of every agent by its rank in leader distance.

    The alive agents are sorted by leader distance; the first N_1 get ring 0,
    the next N_2 ring 1, and so on. Ties break by agent index. Agents beyond
    ``Σ N_i`` (none in a planned run) get the last ring; failed agents get
    the ring they would have had, which is unused.

    With a cost ``|dist_j − d_Li|`` (any convex function of the radial
    difference) this is an optimal assignment of agents to ring slots
    (the sorted matching on a line), the same one
    ``scipy.optimize.linear_sum_assignment`` finds.

    Parameters
    ----------
    dist : array_like, shape (..., N)
        Leader distances (Euclidean or σ-norm: only their order is used).
    alive : array_like of bool, shape (..., N)
    counts : array_like of int, shape (n,)
        Planned agents per ring, N_1 … N_n.

    Returns
    -------
    ndarray of int, shape (..., N)
    """
    dist = np.asarray(dist, dtype=float)
    counts = np.asarray(counts, dtype=int)
    key = np.where(np.asarray(alive, dtype=bool), dist, np.inf)
    order = np.argsort(key, axis=-1, kind="stable")
    n_agents = dist.shape[-1]
    slot_ring = np.minimum(np.repeat(np.arange(counts.shape[0]), counts)[:n_agents], counts.shape[0] - 1)
    slot_ring = np.concatenate([slot_ring, np.full(max(0, n_agents - slot_ring.shape[0]), counts.shape[0] - 1)])
    ring = np.empty(dist.shape, dtype=int)
    np.put_along_axis(ring, order, np.broadcast_to(slot_ring, dist.shape), axis=-1)
    return ring


@dataclass(frozen=True)
class RankedRingAction:
    """γ action of the robust ring mode: each agent is drawn to the ring of its distance rank.

    ``φ(z_i) = φ_L(z_i − d_αL,k(i))`` with ``k(i)`` from :func:`rank_rings`,
    no cut-off, no bump, no amplitude: the agent's own ring is the only
    equilibrium of its γ term, and nothing leaks.

    Attributes
    ----------
    radii : ndarray, shape (n,)
        Ring radii d_Li, increasing.
    counts : ndarray of int, shape (n,)
        N_1 … N_n.
    slope : {"shared", "own"}
        Sigmoid argument scale ``a_σL / d_αL1`` for every ring (``shared``)
        or Assumption 2's ``a_σL / d_αLk`` (``own``).
    fixed : ndarray of int, shape (B, N), optional
        A fixed target ring per agent (e.g. the ranks at t = 0, a lead the
        docs measure). By default the rank is recomputed at every step from
        the current distances.
    """

    radii: np.ndarray
    counts: np.ndarray
    slope: Literal["shared", "own"] = "shared"
    fixed: np.ndarray | None = None

    def __post_init__(self) -> None:
        radii = np.asarray(self.radii, dtype=float)
        counts = np.asarray(self.counts, dtype=int)
        if radii.ndim != 1 or radii.shape != counts.shape or radii.shape[0] < 1:
            raise InputError(f"radii and counts must be 1-D of the same length; got {radii.shape} and {counts.shape}")
        if np.any(np.diff(radii) <= 0) or np.any(radii <= 0) or np.any(counts < 1):
            raise InputError(f"radii must be > 0 and increase, counts >= 1; got {radii}, {counts}")
        if self.slope not in SLOPES:
            raise InputError(f"slope must be one of {SLOPES}; got {self.slope!r}")
        if self.fixed is not None:
            fixed = np.asarray(self.fixed)
            if fixed.ndim != 2 or not np.issubdtype(fixed.dtype, np.integer) or fixed.min() < 0 or fixed.max() >= radii.shape[0]:
                raise InputError(f"fixed must be integer ring indices 0 … {radii.shape[0] - 1} of shape (B, N)")
            object.__setattr__(self, "fixed", fixed)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "counts", counts)

    def targets(self, z: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """Target ring index of every agent, shape (B, N)."""
        if self.fixed is not None:
            return self.fixed
        return rank_rings(z, alive, self.counts)

    def __call__(self, z: np.ndarray, t: float, ctx: StepContext) -> np.ndarray:
        prm = ctx.params
        d_alpha = sigma_norm_scalar(self.radii[None, :], prm.eps_L[:, None])  # (B, n)
        ring = self.targets(z, ctx.active)
        d_own = np.take_along_axis(d_alpha, ring, axis=-1)  # (B, N)
        scale = d_alpha[:, :1] if self.slope == "shared" else d_own
        return phi_L(z - d_own, prm.a_L[:, None], prm.b_L[:, None], scale, prm.a_sigma_L[:, None])
