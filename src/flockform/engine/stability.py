"""Linear stability of one integration step of eq. 3 at the formed polygon.

Near an equilibrium the closed loop of eqs. 3–4 is ``q̈ = J_q δq + J_p δp`` with
the Jacobians ``J_q = ∂u/∂q`` and ``J_p = ∂u/∂p`` (shape (n, n), n = N·D). One
step of the integrators of :func:`flockform.engine.simulate` maps ``(δq, δp)``
by the matrix

* ``euler``:         ``[[I, dt I], [dt J_q, I + dt J_p]]``;
* ``semi-implicit``: ``[[I + dt² J_q, dt (I + dt J_p)], [dt J_q, I + dt J_p]]``.

The step is stable when the spectral radius of that matrix is at most 1. For
one mode with damping c and stiffness k (``J_p = −c``, ``J_q = −k``) the
semi-implicit map loses stability through an eigenvalue −1 (a period-2 flip of
the velocity) when ``2 c dt + k dt² > 4``: damping alone (``c dt < 2``) is not
the limit once the α gradient stiffness adds to it. This is what makes the
``obstacles-moving-leader`` decagon of Table 2 (c1α = 6.6, c2γ = 11.2) flip at
dt = 0.1 (docs/obstacles.md, "Step size").

The functions here are pure (arrays in, numbers out) so that a general
pre-run step-size check can share them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["step_matrix", "spectral_radius", "mode_flip_dt", "largest_stable_dt"]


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
    raise ValueError(f"integrator must be 'euler' or 'semi-implicit'; got {integrator!r}")


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def mode_flip_dt(damping: float, stiffness: float) -> float:
    """Largest dt at which semi-implicit Euler keeps a mode ``ẍ = −k x − c ẋ`` free of the −1 eigenvalue.

    Solves ``k dt² + 2 c dt = 4`` for dt > 0 (``2/c`` when ``k = 0``).

    Parameters
    ----------
    damping, stiffness : float
        c >= 0 and k >= 0, not both zero.
    """
    c, k = float(damping), float(stiffness)
    if c < 0 or k < 0 or (c == 0 and k == 0):
        raise ValueError(f"damping and stiffness must be >= 0 and not both 0; got {damping}, {stiffness}")
    if k == 0:
        return 2.0 / c
    return (-c + np.sqrt(c * c + 4.0 * k)) / k


def largest_stable_dt(jac_q: np.ndarray, jac_p: np.ndarray, integrator: str, dt_max: float = 1.0, tol: float = 1e-4) -> float:
    """Largest dt in (0, dt_max] with spectral radius <= 1 + 1e-9, by bisection.

    Assumes stability is lost once as dt grows (true for the single modes of
    :func:`mode_flip_dt`). Returns ``dt_max`` if it is stable and 0 if even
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
