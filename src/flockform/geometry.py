"""Polygon geometry of the formation: eq. 8 and the interaction range r = κd."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from .errors import InputError

__all__ = ["polygon_spacing", "interaction_range"]


def polygon_spacing(n_agents: ArrayLike, d_L: ArrayLike) -> NDArray[np.float64]:
    """Side of the regular N-gon inscribed in a circle of radius d_L, eq. 8.

    ``d = 2 sin(π / N) d_L``. The paper's own checks: N = 31, d_L = 5 gives
    1.0117; N = 10 gives 3.0902; N = 12 gives 2.5882 (reading 5, docs/readings.md).

    Parameters
    ----------
    n_agents : int or array_like of int, shape (...)
        Number of agents on the circle, N >= 2.
    d_L : float or array_like, broadcastable, > 0
        Circle radius.

    Returns
    -------
    ndarray, shape (...)
    """
    n = np.asarray(n_agents)
    if np.any(n < 2):
        raise InputError(f"n_agents must be >= 2 for eq. 8; got {n_agents!r}")
    d_L = np.asarray(d_L, dtype=float)
    if np.any(d_L <= 0):
        raise InputError(f"d_L must be > 0; got {d_L!r}")
    return 2.0 * np.sin(np.pi / n.astype(float)) * d_L


def interaction_range(d: ArrayLike, kappa: ArrayLike) -> NDArray[np.float64]:
    """Agent–agent interaction range ``r = κ d`` with ``1 < κ ≪ 2`` (text below eq. 7).

    Parameters
    ----------
    d : float or array_like, shape (...)
        Desired adjacent distance (eq. 8).
    kappa : float or array_like, broadcastable to ``d``

    Returns
    -------
    ndarray, shape of ``d`` and ``kappa`` broadcast together
    """
    return np.asarray(kappa, dtype=float) * np.asarray(d, dtype=float)
