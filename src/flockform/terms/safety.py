"""A discrete-time control-barrier-function filter that keeps every agent out of every obstacle.

The paper's β term of eq. 4 is a soft barrier: its repulsion vanishes at the
obstacle surface, so an agent pushed hard enough crosses it (docs/obstacles.md).
This filter is an *addition* to eq. 4, switched on by ``obstacles.safety =
"cbf"``: after the terms of eq. 4 have been summed into the commanded
acceleration ``u_i``, it replaces ``u_i`` by the closest acceleration (in the
Euclidean norm) that keeps the agent's next controllable position outside every
obstacle. Agents that are not at risk keep ``u_i`` unchanged.

Exactness for the discrete step
-------------------------------
The integrators of eq. 3 (:func:`flockform.engine.simulate`) move an agent by

* ``euler``:         ``q_{k+1} = q_k + dt p_k``, ``p_{k+1} = p_k + dt u_k``;
* ``semi-implicit``: ``p_{k+1} = p_k + dt u_k``, ``q_{k+1} = q_k + dt p_{k+1}``.

In both, the first position that ``u_k`` moves is

``x(u_k) = z_k + dt p_k + dt² u_k``,

with the *anchor* ``z_k = q_{k+1} = q_k + dt p_k`` (euler: ``q_{k+1}`` no longer
depends on ``u_k``; ``x = q_{k+2}``) or ``z_k = q_k`` (semi-implicit;
``x = q_{k+1}``). ``x`` is reached at ``t_x = t_k + 2 dt`` (euler) or
``t_k + dt`` (semi-implicit). ``x`` is affine in ``u_k``, so the filter works
on exactly the positions the integrator produces, at any ``dt``.

For obstacle ``j`` let ``h_j(x) = ‖x − y_j‖ − R_j`` (circle or sphere) or
``h_j(x) = a_j·(x − y_j)`` (wall), and let ``n_j`` be the outward unit normal
at the anchor (``(z − y_j)/‖z − y_j‖`` for a circle, ``a_j`` for a wall). The
half-space ``H_j(x) = n_j·(x − y_j) − R_j ≥ s`` lies outside the obstacle
(Cauchy–Schwarz: ``‖x − y_j‖ ≥ n_j·(x − y_j)``), so ``h_j(x) ≥ H_j(x)``, with
equality at the anchor. The filter imposes the discrete barrier condition

``H_j(x(u)) ≥ s_j,   s_j = m + (1 − λ)(h_j(z) − m),   λ = 1 − exp(−α dt)``,

for every obstacle ``j``, with the rate ``α = safety_rate`` (1/s) and the
margin ``m = safety_margin``. For ``h_j(z) > 0`` this gives
``h_j(x) ≥ s_j > 0`` whenever ``h_j(z) > 0``: an agent's clearance can shrink
toward ``m`` by at most the factor ``1 − λ`` per step and never reaches zero,
whatever the step size. By induction every position the integrator produces
lies outside every obstacle at rest, given that the first positions do (the
start is checked; the euler anchor ``q_1 = q_0 + dt p_0`` too).

The constraints are linear in ``u``: ``n_j·u ≥ b_j`` with
``b_j = (s_j + R_j + n_j·y_j − n_j·(z + dt p)) / dt²``. The filter solves
``min ‖u − u_nom‖²`` subject to them in closed form by enumerating active sets
of at most D constraints among the (at most :data:`MAX_ACTIVE`) constraints
with the smallest slack at ``u_nom``, and keeps the feasible candidate closest
to ``u_nom``: the optimum of a convex QP in D dimensions is the projection onto
the affine hull of at most D linearly independent active constraints. If no
candidate satisfies *every* constraint (numerically degenerate sets, or more
than ``MAX_ACTIVE`` binding obstacles), the filter falls back to the stopping
acceleration ``u = −p/dt``, which puts ``x`` at the anchor and keeps
``h_j(x) = h_j(z) > 0``: the guarantee never depends on the QP.

Moving obstacles: the constraint uses each obstacle's position at ``t_x``. If
an obstacle moves onto an agent's anchor within one step (``h_j(z) ≤ 0`` at
``t_x``), the filter asks for ``s_j = m`` (move out in one step); that need not
be feasible, so for moving obstacles the guarantee holds only while every
obstacle moves less per step than the clearance it keeps to each agent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .control import StepContext
from ..obstacles import ObstacleField
from ..errors import InputError

__all__ = ["SafetyFilter", "MAX_ACTIVE", "barrier_decay", "safe_acceleration"]

#: Constraints per agent considered by the closed-form QP (those with the least slack).
MAX_ACTIVE = 4

#: Below this anchor–centre distance the outward normal of a circle is undefined.
_CENTRE_FLOOR = 1e-12


def barrier_decay(rate: float, dt: float) -> float:
    """``λ = 1 − exp(−α dt)``: the fraction of its clearance an agent may lose per step.

    Parameters
    ----------
    rate : float
        α in 1/s, > 0.
    dt : float
        Step in s, > 0.
    """
    if not (math.isfinite(rate) and rate > 0 and math.isfinite(dt) and dt > 0):
        raise InputError(f"rate and dt must be finite and > 0; got {rate!r}, {dt!r}")
    return -math.expm1(-rate * dt)


def safe_acceleration(u_nom: np.ndarray, normals: np.ndarray, bounds: np.ndarray, u_stop: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """Closest acceleration to ``u_nom`` with ``normals·u ≥ bounds``, or ``u_stop`` if none is found.

    Parameters
    ----------
    u_nom : ndarray, shape (M, D)
        Nominal accelerations of the M agents that violate a constraint.
    normals : ndarray, shape (M, K, D)
        Unit constraint normals.
    bounds : ndarray, shape (M, K)
    u_stop : ndarray, shape (M, D)
        Fallback that satisfies the barrier condition in the sense of the module docstring.
    tol : ndarray, shape (M,)
        Accepted violation of ``normals·u ≥ bounds`` (in acceleration units).

    Returns
    -------
    ndarray, shape (M, D)
    """
    M, K, D = normals.shape
    slack = np.einsum("mkd,md->mk", normals, u_nom) - bounds
    k_use = min(K, MAX_ACTIVE)
    order = np.argsort(slack, axis=1)[:, :k_use]
    G = np.take_along_axis(normals, order[..., None], axis=1)
    b = np.take_along_axis(bounds, order, axis=1)
    found = np.all(slack >= -tol[:, None], axis=1)  # the empty active set: u_nom itself
    best = np.where(found[:, None], u_nom, u_stop)
    best_cost = np.where(found, 0.0, np.inf)
    for size in range(1, min(D, k_use) + 1):
        for subset in combinations(range(k_use), size):
            Gs = G[:, subset, :]  # (M, s, D)
            rhs = b[:, subset] - np.einsum("msd,md->ms", Gs, u_nom)
            gram = np.einsum("msd,mtd->mst", Gs, Gs)
            if size == 1:
                ok = np.ones(M, dtype=bool)
                lam = rhs / gram[:, :, 0]
            else:
                det = np.linalg.det(gram)
                ok = det > 1e-10
                safe_gram = np.where(ok[:, None, None], gram, np.eye(size))
                lam = np.linalg.solve(safe_gram, rhs[..., None])[..., 0]
            cand = u_nom + np.einsum("msd,ms->md", Gs, lam)
            feasible = ok & np.all(np.einsum("mkd,md->mk", normals, cand) - bounds >= -tol[:, None], axis=1)
            cost = np.einsum("md,md->m", cand - u_nom, cand - u_nom)
            better = feasible & (cost < best_cost)
            best = np.where(better[:, None], cand, best)
            best_cost = np.where(better, cost, best_cost)
            found |= feasible
    return np.where(found[:, None], best, u_stop)


@dataclass(frozen=True)
class SafetyFilter:
    """The barrier filter of the module docstring for an :class:`~flockform.obstacles.ObstacleField`.

    Parameters
    ----------
    field : ObstacleField
    rate : float
        α in 1/s: the clearance may decay at most like ``exp(−α t)``.
    margin : float
        m in metres, > 0: the clearance the decay tends to (it absorbs rounding).
    """

    field: ObstacleField
    rate: float = 2.0
    margin: float = 1e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"rate must be finite and > 0; got {self.rate!r}")
        if not (math.isfinite(self.margin) and self.margin > 0):
            raise InputError(f"margin must be finite and > 0; got {self.margin!r}")

    def constraints(self, z: np.ndarray, t_x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Outward normals at the anchors, the offsets and the anchors' clearances at time ``t_x``.

        Parameters
        ----------
        z : ndarray, shape (B, N, D)
            Anchors.
        t_x : float

        Returns
        -------
        normals : ndarray, shape (B, N, K, D)
        offsets : ndarray, shape (B, N, K)
            ``R_j + n_j·y_j`` (circles) or ``a_j·y_j`` (walls), so that ``H_j(x) = n_j·x − offset``.
        clearance : ndarray, shape (B, N, K)
            ``h_j(z)``.
        """
        f = self.field
        normals, offsets, clear = [], [], []
        if f.circle_paths:
            y = f.centers(t_x)  # (Kc, D)
            rel = z[:, :, None, :] - y
            dist = np.sqrt(np.einsum("bnkd,bnkd->bnk", rel, rel))
            n = rel / np.maximum(dist, _CENTRE_FLOOR)[..., None]
            normals.append(n)
            offsets.append(f.radii + np.einsum("bnkd,kd->bnk", n, y))
            clear.append(dist - f.radii)
        if f.wall_paths:
            pts = f._wall_points(t_x)
            shape = z.shape[:2] + f.normals.shape
            normals.append(np.broadcast_to(f.normals, shape))
            off = np.einsum("wd,wd->w", pts, f.normals)
            offsets.append(np.broadcast_to(off, shape[:-1]))
            clear.append(np.einsum("bnd,wd->bnw", z, f.normals) - off)
        return np.concatenate(normals, axis=2), np.concatenate(offsets, axis=2), np.concatenate(clear, axis=2)

    def __call__(self, ctx: StepContext, u: np.ndarray, dt: float, integrator: str) -> np.ndarray:
        """Filtered accelerations, shape (B, N, D); inactive agents keep ``u``.

        Parameters
        ----------
        ctx : StepContext
            The step's positions and velocities (B, N, D) and the active mask (B, N).
        u : ndarray, shape (B, N, D)
            The commanded acceleration of eq. 4.
        dt : float
        integrator : {"euler", "semi-implicit"}
        """
        if integrator == "euler":
            z, t_x = ctx.q + dt * ctx.p, ctx.t + 2 * dt
        else:
            z, t_x = ctx.q, ctx.t + dt
        base = z + dt * ctx.p  # x(u) = base + dt² u
        normals, offsets, h = self.constraints(z, t_x)
        lam = barrier_decay(self.rate, dt)
        m = self.margin
        s = np.where(h > 0, m + (1.0 - lam) * (h - m), m)
        bounds = (s + offsets - np.einsum("bnkd,bnd->bnk", normals, base)) / (dt * dt)
        slack = np.einsum("bnkd,bnd->bnk", normals, u) - bounds
        risky = np.any(slack < 0, axis=2) & ctx.active
        if not risky.any():
            return u
        idx = np.nonzero(risky)
        u_nom = u[idx]
        u_stop = -ctx.p[idx] / dt
        # accept a violation of 1e-3 λ m: the clearance then stays >= s − 1e-3 λ m >= 0.999 λ m > 0
        tol = np.full(u_nom.shape[0], 1e-3 * lam * m / (dt * dt))
        out = u.copy()
        out[idx] = safe_acceleration(u_nom, normals[idx], bounds[idx], u_stop, tol)
        return out
