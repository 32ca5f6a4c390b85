"""Ring planner of the multi-circle formation (Sec. II-E, Sec. III-D, Table 3).

From the first ring's agent count N_1 and radius d_L1, and either the other
rings' counts or their radii, :func:`plan_rings` computes

* the common spacing ``d = 2 sin(π/N_1) d_L1`` (eq. 8), shared by every ring;
* each ring's radius ``d_Li = d / (2 sin(π/N_i))`` (eq. 8 solved for d_L) when
  counts are given, or each ring's count ``N_i = ⌊π / arcsin(d / (2 d_Li))⌋``
  (the most agents that fit at a spacing of at least d, up to a slack of
  1e-3 on the count) when radii are given;
* each inner ring's leader cut-off ``r_Li = d_Li cos(π/N_i) + (√3/2) d − d_ε``
  (eqs. 11–12); the last ring has none (eq. 9);
* the total number of agents ``Σ N_i``,

and checks Assumption 4 (eq. 13): the α interaction range ``r = κ d`` must be
less than the gap between every two adjacent rings. The paper's Table 3 cases
come out as docs/readings.md (reading 8) lists them (a test checks it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .errors import InputError, RingPlanError

__all__ = ["RingPlanError", "RingPlan", "plan_rings"]

#: Slack on ``π / arcsin(d / (2 d_Li))`` before rounding down, so that radii
#: rounded to four decimals (as printed in Table 3) still give their eq. 8 count.
_COUNT_TOL = 1e-3


@dataclass(frozen=True)
class RingPlan:
    """A planned multi-circle formation (all lengths Euclidean).

    Attributes
    ----------
    counts : ndarray of int, shape (n,)
        Agents per ring, inside out.
    radii : ndarray, shape (n,)
        Ring radii d_L1 < … < d_Ln.
    spacing : float
        The common desired adjacent distance d (eq. 8 on the first ring).
    kappa : float
        κ of the α interaction range ``r = κ d``.
    d_eps : float
        d_ε of eq. 12.
    extra_distance : ndarray, shape (n - 1,)
        ``d_Le_i = d_Li cos(π/N_i) + (√3/2) d``, the leader distance of an
        extra agent pushed off ring i (eq. 11).
    cutoffs : ndarray, shape (n - 1,)
        ``r_Li = d_Le_i − d_ε`` (eq. 12) of rings 1 … n−1.
    """

    counts: np.ndarray
    radii: np.ndarray
    spacing: float
    kappa: float
    d_eps: float
    extra_distance: np.ndarray
    cutoffs: np.ndarray

    @property
    def n_rings(self) -> int:
        """Number of rings n."""
        return int(self.counts.shape[0])

    @property
    def total(self) -> int:
        """Total number of agents ``Σ N_i``."""
        return int(self.counts.sum())

    @property
    def interaction_range(self) -> float:
        """α interaction range ``r = κ d`` (text below eq. 7)."""
        return self.kappa * self.spacing

    @property
    def gaps(self) -> np.ndarray:
        """Radial gaps ``d_Li − d_L(i−1)``, shape (n − 1,), the right side of eq. 13."""
        return np.diff(self.radii)

    @property
    def ring_spacing(self) -> np.ndarray:
        """Adjacent distance on each full ring, ``2 sin(π/N_i) d_Li`` (eq. 8), shape (n,).

        Equal to d on every ring planned from counts; at least d on rings
        planned from radii.
        """
        return 2.0 * np.sin(np.pi / self.counts) * self.radii

    def table(self) -> list[dict]:
        """One row per ring: ``ring, count, radius, spacing, extra_distance, cutoff, gap``.

        ``extra_distance``, ``cutoff`` are None on the last ring and ``gap``
        (to the previous ring) is None on the first.
        """
        rows = []
        for i in range(self.n_rings):
            inner = i < self.n_rings - 1
            rows.append(
                {
                    "ring": i + 1,
                    "count": int(self.counts[i]),
                    "radius": float(self.radii[i]),
                    "spacing": float(self.ring_spacing[i]),
                    "extra_distance": float(self.extra_distance[i]) if inner else None,
                    "cutoff": float(self.cutoffs[i]) if inner else None,
                    "gap": float(self.gaps[i - 1]) if i > 0 else None,
                }
            )
        return rows


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise RingPlanError(f"{name} must be > 0; got {value!r}")
    return v


def plan_rings(
    first_count: int,
    first_radius: float,
    *,
    counts: Sequence[int] | None = None,
    radii: Sequence[float] | None = None,
    kappa: float,
    d_eps: float,
) -> RingPlan:
    """Plan a multi-circle formation (eqs. 8, 11–13).

    Parameters
    ----------
    first_count : int
        N_1 >= 2, agents on the innermost ring.
    first_radius : float
        d_L1 > 0, radius of the innermost ring.
    counts : sequence of int, optional
        N_2 … N_n. Each ring's radius follows from eq. 8 at the common d.
    radii : sequence of float, optional
        d_L2 … d_Ln instead of the counts (strictly increasing, > d_L1). Each
        ring holds the most agents that fit at spacing >= d.
    kappa : float
        κ in (1, 2): interaction range ``r = κ d``.
    d_eps : float
        d_ε > 0 of eq. 12.

    Returns
    -------
    RingPlan

    Raises
    ------
    RingPlanError
        For invalid arguments, a cut-off that does not lie outside its own
        ring (d_ε too large), or a violation of Assumption 4 (eq. 13); the
        message names the rings and the numbers.
    """
    if (counts is None) == (radii is None):
        raise RingPlanError("give exactly one of counts (N_2 … N_n) or radii (d_L2 … d_Ln)")
    n1 = int(first_count)
    if n1 != first_count or n1 < 2:
        raise RingPlanError(f"first_count must be an integer >= 2 (eq. 8); got {first_count!r}")
    r1 = _positive("first_radius", first_radius)
    kappa = float(kappa)
    if not 1.0 < kappa < 2.0:
        raise RingPlanError(f"kappa must lie in (1, 2) (r = κd, 1 < κ ≪ 2); got {kappa!r}")
    d_eps = _positive("d_eps", d_eps)
    d = 2.0 * np.sin(np.pi / n1) * r1  # eq. 8

    if counts is not None:
        others = [int(c) for c in counts]
        if not others or any(c != c0 or c < 2 for c, c0 in zip(others, counts)):
            raise RingPlanError(f"counts must be a non-empty list of integers >= 2; got {list(counts)!r}")
        n = np.array([n1, *others], dtype=int)
        radius = d / (2.0 * np.sin(np.pi / n))  # eq. 8 solved for d_L
    else:
        rs = [_positive(f"radii[{k}]", v) for k, v in enumerate(radii)]
        if not rs:
            raise RingPlanError("radii must be a non-empty list")
        radius = np.array([r1, *rs])
        too_small = np.flatnonzero(radius[1:] < d / 2.0)
        if too_small.size:
            k = int(too_small[0]) + 2
            raise RingPlanError(f"ring {k}: radius {radius[k - 1]:.4f} is below d/2 = {d / 2:.4f}; no two agents fit at spacing d")
        n = np.concatenate([[n1], np.floor(np.pi / np.arcsin(d / (2.0 * radius[1:])) + _COUNT_TOL).astype(int)])

    order = np.flatnonzero(np.diff(radius) <= 0)
    if order.size:
        i = int(order[0]) + 1
        raise RingPlanError(f"ring radii must increase outwards: ring {i} has radius {radius[i - 1]:.4f}, ring {i + 1} has {radius[i]:.4f}")

    extra = radius[:-1] * np.cos(np.pi / n[:-1]) + np.sqrt(3.0) / 2.0 * d  # eq. 11: d_Le = d_h + d_r
    cutoffs = extra - d_eps  # eq. 12
    inside = np.flatnonzero(cutoffs <= radius[:-1])
    if inside.size:
        i = int(inside[0]) + 1
        raise RingPlanError(
            f"ring {i}: cut-off r_L{i} = {cutoffs[i - 1]:.4f} (eq. 12, d_eps = {d_eps}) does not lie outside its radius "
            f"d_L{i} = {radius[i - 1]:.4f}; lower d_eps below {extra[i - 1] - radius[i - 1]:.4f}"
        )
    r = kappa * d
    bad = np.flatnonzero(r >= np.diff(radius))
    if bad.size:
        i = int(bad[0]) + 1
        gap = radius[i] - radius[i - 1]
        raise RingPlanError(
            f"Assumption 4 (eq. 13) violated between ring {i} and ring {i + 1}: interaction range r = κd = "
            f"{kappa} × {d:.4f} = {r:.4f} is not less than the gap d_L{i + 1} − d_L{i} = {radius[i]:.4f} − {radius[i - 1]:.4f} = {gap:.4f}"
        )
    return RingPlan(counts=n, radii=radius, spacing=float(d), kappa=kappa, d_eps=d_eps, extra_distance=extra, cutoffs=cutoffs)
