"""How pairwise laws are mapped over agent pairs: dense or neighbour-list.

A *pairwise law* turns squared distances of pairs into two coefficients,
``(c_q, c_p)``, and a backend returns, for every agent i,

    Σ_j  c_q(i, j) (q_j − q_i) + c_p(i, j) (p_j − p_i)

over the pairs it considers. The law never knows whether it sees a dense
``(B, N, N)`` matrix or a flat list of ``P`` pairs: its parameters arrive
already broadcast to the pair layout. This keeps the scalar laws
(:mod:`flockform.potentials`) apart from the mapping, as in jax-md, and lets a
neighbour-list backend replace the dense one; a test checks both agree.
"""

from __future__ import annotations

from typing import Callable, Mapping, Protocol

import numpy as np

from .errors import InputError

__all__ = ["PairwiseLaw", "PairBackend", "DensePairs", "KDTreePairs", "make_backend"]

#: ``law(sq_dist, params) -> (c_q, c_p)``, each of the shape of ``sq_dist``.
PairwiseLaw = Callable[[np.ndarray, Mapping[str, np.ndarray]], tuple[np.ndarray, np.ndarray]]


class PairBackend(Protocol):
    """Maps a :data:`PairwiseLaw` over the pairs of a batch."""

    name: str

    def pair_sum(
        self,
        q: np.ndarray,
        p: np.ndarray,
        sensed: np.ndarray,
        law: PairwiseLaw,
        params: Mapping[str, np.ndarray],
        cutoff: np.ndarray,
    ) -> np.ndarray:
        """Return the summed pair terms, shape ``(B, N, D)``.

        Parameters
        ----------
        q, p : ndarray, shape (B, N, D)
        sensed : ndarray of bool, shape (B, N)
            Agents that can be neighbours; pairs with an unsensed agent are skipped.
        law : PairwiseLaw
        params : mapping of str to ndarray, each shape (B,)
        cutoff : ndarray, shape (B,)
            Euclidean range beyond which the law is zero (``r`` of eq. 1).
        """
        ...


class DensePairs:
    """All ``N²`` pairs of every batch member, evaluated as ``(B, N, N)`` arrays."""

    name = "dense"

    def pair_sum(self, q, p, sensed, law, params, cutoff):
        """See :meth:`PairBackend.pair_sum`: the summed pair terms, shape (B, N, D)."""
        diff_q = q[:, None, :, :] - q[:, :, None, :]  # [b, i, j] = q_j - q_i
        sq = np.einsum("bijd,bijd->bij", diff_q, diff_q)
        c_q, c_p = law(sq, {k: v[:, None, None] for k, v in params.items()})
        n = q.shape[1]
        mask = sensed[:, None, :] & sensed[:, :, None] & ~np.eye(n, dtype=bool)[None]
        c_q = np.where(mask, c_q, 0.0)
        c_p = np.where(mask, c_p, 0.0)
        grad = np.einsum("bij,bijd->bid", c_q, diff_q)
        cons = np.einsum("bij,bjd->bid", c_p, p) - c_p.sum(axis=2)[..., None] * p
        return grad + cons


class KDTreePairs:
    """Neighbour-list backend: pairs within the cut-off from ``scipy.spatial.cKDTree``.

    Builds one tree per batch member per call, so the cost grows like
    ``N log N + P`` instead of ``N²``; it pays for large N (see
    ``benchmarks/bench_step.py``).
    """

    name = "kdtree"

    def pair_sum(self, q, p, sensed, law, params, cutoff):
        """See :meth:`PairBackend.pair_sum`: the summed pair terms, shape (B, N, D)."""
        from scipy.spatial import cKDTree  # imported on first use: scipy.spatial costs 0.2 s at startup

        B, N, D = q.shape
        out = np.zeros_like(q)
        for b in range(B):
            idx = np.flatnonzero(sensed[b])
            if idx.size < 2:
                continue
            pairs = cKDTree(q[b, idx]).query_pairs(float(cutoff[b]), output_type="ndarray")
            if pairs.size == 0:
                continue
            i, j = idx[pairs[:, 0]], idx[pairs[:, 1]]
            dq = q[b, j] - q[b, i]
            dp = p[b, j] - p[b, i]
            sq = np.einsum("pd,pd->p", dq, dq)
            c_q, c_p = law(sq, {k: v[b] for k, v in params.items()})
            f = c_q[:, None] * dq + c_p[:, None] * dp  # force on i from j; on j it is -f
            for k in range(D):
                out[b, :, k] += np.bincount(i, weights=f[:, k], minlength=N) - np.bincount(j, weights=f[:, k], minlength=N)
        return out


#: The pair backends, by name: the one list of them.
PAIR_BACKENDS: dict[str, type] = {"dense": DensePairs, "kdtree": KDTreePairs}


def make_backend(name: str) -> PairBackend:
    """Return a new pair backend called ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`PAIR_BACKENDS` (``"dense"`` or ``"kdtree"``).

    Returns
    -------
    PairBackend
    """
    try:
        return PAIR_BACKENDS[name]()
    except KeyError:
        raise InputError(f"pair backend must be one of {sorted(PAIR_BACKENDS)}; got {name!r}") from None
