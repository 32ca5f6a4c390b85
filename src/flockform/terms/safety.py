"""A discrete-time control-barrier-function filter that keeps every agent out of every obstacle.

The paper's β term of eq. 4 is a soft barrier: its repulsion vanishes at the
obstacle surface, so an agent pushed hard enough crosses it (docs/obstacles.md).
This filter is an *addition* to eq. 4, switched on by ``obstacles.safety =
"cbf"``: after the terms of eq. 4 have been summed into the commanded
acceleration ``u_i``, it replaces ``u_i`` by the closest acceleration (in the
Euclidean norm) that keeps the agent's next controllable position outside every
obstacle. Agents that are not at risk keep ``u_i`` unchanged. The equation
labels S1–S6 are those of docs/obstacles.md, "Safety filter".

Exactness for the discrete step
-------------------------------
The integrators of eq. 3 (:func:`flockform.engine.simulate`) move an agent by

* ``euler``:         ``q_{k+1} = q_k + dt p_k``, ``p_{k+1} = p_k + dt u_k``;
* ``semi-implicit``: ``p_{k+1} = p_k + dt u_k``, ``q_{k+1} = q_k + dt p_{k+1}``.

In both, the first position that ``u_k`` moves is (S1)

``x(u_k) = z_k + dt p_k + dt² u_k``,

with the *anchor* ``z_k = q_{k+1} = q_k + dt p_k`` (euler: ``q_{k+1}`` no longer
depends on ``u_k``; ``x = q_{k+2}``) or ``z_k = q_k`` (semi-implicit;
``x = q_{k+1}``). ``x`` is reached at ``t_x = t_k + 2 dt`` (euler) or
``t_k + dt`` (semi-implicit); in both the anchor is the position at
``t_x − dt``. ``x`` is affine in ``u_k``, so the filter works on exactly the
positions the integrator produces, at any ``dt``.

For obstacle ``j`` *at time* ``t_x`` let ``h_j(x) = ‖x − y_j‖ − R_j`` (circle or
sphere) or ``h_j(x) = a_j·(x − y_j)`` (wall), and let ``n_j`` be the outward unit
normal at the anchor (``(z − y_j)/‖z − y_j‖`` from the obstacle's centre at
``t_x``, for a circle; ``a_j`` for a wall). The half-space (S2)
``H_j(x) = n_j·(x − y_j) − R_j ≥ s`` lies outside the obstacle's position at
``t_x`` for every ``s > 0`` (Cauchy–Schwarz: ``‖x − y_j‖ ≥ n_j·(x − y_j)``), so
``h_j(x) ≥ H_j(x)``, with equality at the anchor. The filter imposes the
discrete barrier condition (S3)

``H_j(x(u)) ≥ s_j,   s_j = m + (1 − λ)(h_j(z) − m) if h_j(z) > 0, else s_j = m,   λ = 1 − exp(−α dt)``,

for every obstacle ``j``, with the rate ``α = safety_rate`` (1/s) and the
margin ``m = safety_margin``. Both branches give ``s_j ≥ λ m > 0``, so any ``u``
that meets (S3) puts ``x`` outside every obstacle at ``t_x``, whatever the
anchor's clearance, also when a moving obstacle has reached the anchor
(``h_j(z) ≤ 0``: the agent is moved out of it). For an obstacle at rest
``h_j(z) > 0`` always (below), and the clearance shrinks toward ``m`` by at most
the factor ``1 − λ`` per step.

The constraints are linear in ``u``: (S4) ``n_j·u ≥ b_j`` with
``b_j = (s_j + R_j + n_j·y_j − n_j·(z + dt p)) / dt²``. The filter solves
``min ‖u − u_nom‖²`` subject to them in closed form by enumerating active sets
of at most D constraints among the (at most :data:`MAX_ACTIVE`) constraints
with the smallest slack at ``u_nom``, and keeps the feasible candidate closest
to ``u_nom``: the optimum of a convex QP in D dimensions is the projection onto
the affine hull of at most D linearly independent active constraints.

Fallback
--------
If no candidate satisfies *every* constraint (the half-spaces have no common
point, numerically degenerate sets, or more than ``MAX_ACTIVE`` binding
obstacles), the filter moves the agent to the fallback position (S5)

``x_fb = z + Δ_i``,  ``i = argmax over {rest} ∪ {moving obstacles}`` of ``min_j h_j(z + Δ_i)``,

where ``Δ_i`` is obstacle ``i``'s displacement over ``[t_x − dt, t_x]`` (its
centre's for a circle, ``(a_i·Δy_i) a_i`` for a wall) and ``Δ_rest = 0``: the
agent either stops at its anchor or moves with one obstacle, whichever keeps
the larger clearance to all obstacles at ``t_x``. Its acceleration is
``u = −p/dt + Δ_i/dt²``; with obstacles at rest only it is ``u = −p/dt``.

Why ``x_fb`` is outside: the anchor was outside every obstacle at ``t_x − dt``
(induction), with clearance ``c_j > 0``. Moving with obstacle ``i`` keeps that
clearance to ``i`` exactly (``h_i(z + Δ_i)`` at ``t_x`` equals ``c_i``); stopping
keeps ``h_j(z)`` at ``t_x``. If no obstacle covers the anchor at ``t_x``, the
stop is outside every obstacle. If obstacle ``i`` covers it, the anchor lies in
obstacle ``i``, so it is at least their surface gap ``g_ij(t_x)`` from every other
obstacle ``j``, and ``z + Δ_i`` at least ``g_ij(t_x) − ‖Δ_i‖``. Hence the validity
condition (S6), checked by :func:`moving_obstacle_problems` before a run: every
moving obstacle ``i`` moves less per step than its surface gap to any other
obstacle ``j`` at any time, ``v_i dt < min_t g_ij(t)`` (``v_i`` its largest
speed; for a wall the speed along its normal). Under (S6) at most one obstacle
covers an anchor, the fallback is outside every obstacle, and by induction
every position the integrator produces is, given that the first anchors are
(the start is checked at t = 0, the euler anchor ``q_1 = q_0 + dt p_0`` at
t = dt): the guarantee never depends on the QP. A lone moving obstacle, or
moving obstacles far enough apart, may move at any speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .control import StepContext
from ..leader import Stationary, Waypoints
from ..obstacles import ObstacleField
from ..errors import InputError

__all__ = ["SafetyFilter", "MAX_ACTIVE", "barrier_decay", "safe_acceleration", "moving_obstacle_problems", "surface_gap_minimum"]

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
        """Outward normals at the anchors, the offsets and the anchors' clearances at time ``t_x`` (eq. S2).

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

    def displacements(self, t_x: float, dt: float) -> np.ndarray:
        """``Δ_j`` of eq. S5: each obstacle's translation over ``[t_x − dt, t_x]``, shape (K, D).

        A circle's is its centre's displacement; a wall's is the component of
        its point's displacement along its normal (motion along the wall does
        not move the half-plane).
        """
        f = self.field
        parts = []
        if f.circle_paths:
            parts.append(f.centers(t_x) - f.centers(t_x - dt))
        if f.wall_paths:
            along = np.einsum("wd,wd->w", f._wall_points(t_x) - f._wall_points(t_x - dt), f.normals)
            parts.append(along[:, None] * f.normals)
        return np.concatenate(parts, axis=0)

    def fallback_shift(self, z: np.ndarray, t_x: float, dt: float) -> np.ndarray:
        """The translation ``x_fb − z`` of eq. S5 for anchors ``z`` (M, D), shape (M, D).

        Zero (stop at the anchor) unless moving with one obstacle keeps a larger
        smallest clearance to every obstacle at ``t_x``; ties keep the stop.
        """
        shifts = self.displacements(t_x, dt)
        moving = np.any(shifts != 0.0, axis=1)
        if not moving.any():
            return np.zeros_like(z)
        options = np.concatenate([np.zeros((1, z.shape[-1])), shifts[moving]], axis=0)  # (C, D), the stop first
        worst = self.field.clearance(z[:, None, :] + options, t_x).min(axis=-1)  # (M, C)
        return options[np.argmax(worst, axis=1)]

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
        base = z + dt * ctx.p  # x(u) = base + dt² u, eq. S1
        normals, offsets, h = self.constraints(z, t_x)
        lam = barrier_decay(self.rate, dt)
        m = self.margin
        s = np.where(h > 0, m + (1.0 - lam) * (h - m), m)  # eq. S3
        bounds = (s + offsets - np.einsum("bnkd,bnd->bnk", normals, base)) / (dt * dt)  # eq. S4
        slack = np.einsum("bnkd,bnd->bnk", normals, u) - bounds
        risky = np.any(slack < 0, axis=2) & ctx.active
        if not risky.any():
            return u
        idx = np.nonzero(risky)
        u_nom = u[idx]
        u_stop = -ctx.p[idx] / dt + self.fallback_shift(z[idx], t_x, dt) / (dt * dt)  # eq. S5
        # accept a violation of 1e-3 λ m: the clearance then stays >= s − 1e-3 λ m >= 0.999 λ m > 0
        tol = np.full(u_nom.shape[0], 1e-3 * lam * m / (dt * dt))
        out = u.copy()
        out[idx] = safe_acceleration(u_nom, normals[idx], bounds[idx], u_stop, tol)
        return out


def _breakpoints(path, name: str) -> np.ndarray:
    """Times at which ``path`` may change velocity (empty at rest)."""
    if isinstance(path, Stationary):
        return np.zeros(0)
    if isinstance(path, Waypoints):
        return path.times
    raise InputError(f"obstacles.{name}: the safety filter's validity check (eq. S6) needs a path at rest or piecewise linear; got {type(path).__name__}")


def _max_speed(path, t_end: float, normal: np.ndarray | None = None) -> float:
    """Largest speed of ``path`` on [0, t_end] (along ``normal`` if given), m/s."""
    if not isinstance(path, Waypoints) or len(path.times) < 2:
        return 0.0
    steps = np.diff(path.points, axis=0)
    if normal is not None:
        steps = (steps @ normal)[:, None]
    speed = np.linalg.norm(steps, axis=1) / np.diff(path.times)
    live = (path.times[1:] > 0.0) & (path.times[:-1] < t_end)
    return float(speed[live].max()) if live.any() else 0.0


def surface_gap_minimum(field: ObstacleField, i: int, j: int, t_end: float) -> tuple[float, float]:
    """Smallest surface gap ``min_t g_ij(t)`` of obstacles ``i`` and ``j`` (K order) on [0, t_end], and when.

    Both paths are piecewise linear, so on each interval between their
    breakpoints the centre difference ``r(t)`` is linear: ``‖r‖`` is smallest at
    the projection of the origin onto the segment (circle–circle), the signed
    distance of a wall is linear (circle–wall, antiparallel walls). Two walls
    that are not antiparallel intersect: ``−inf``.

    Parameters
    ----------
    field : ObstacleField
    i, j : int
        Obstacle indices on the K axis (circles first, then walls).
    t_end : float

    Returns
    -------
    gap : float
        Metres; ``≤ 0`` where the obstacles overlap.
    t : float
        A time at which it is reached, s.
    """
    f = field
    kc = len(f.circle_paths)
    paths = list(f.circle_paths) + list(f.wall_paths)
    names = f.names
    if i >= kc and j >= kc:  # wall–wall
        a_i, a_j = f.normals[i - kc], f.normals[j - kc]
        if float(a_i @ a_j) > -1.0 + 1e-12:
            return -math.inf, 0.0
    times = np.unique(np.clip(np.concatenate([[0.0, t_end], _breakpoints(paths[i], names[i]), _breakpoints(paths[j], names[j])]), 0.0, t_end))
    best, when = math.inf, 0.0
    for a, b in zip(times[:-1], times[1:]) if len(times) > 1 else [(times[0], times[0])]:
        ya, yb = paths[i].position(a), paths[i].position(b)
        wa, wb = paths[j].position(a), paths[j].position(b)
        if i < kc and j < kc:
            r0, w = ya - wa, (yb - wb) - (ya - wa)
            ww = float(w @ w)
            frac = min(max(-float(r0 @ w) / ww, 0.0), 1.0) if ww > 0 else 0.0
            gap = float(np.linalg.norm(r0 + frac * w)) - f.radii[i] - f.radii[j]
            t = a + frac * (b - a)
        else:
            if i < kc:  # circle i, wall j
                c0, c1, p0, p1, normal, radius = ya, yb, wa, wb, f.normals[j - kc], f.radii[i]
            elif j < kc:  # wall i, circle j
                c0, c1, p0, p1, normal, radius = wa, wb, ya, yb, f.normals[i - kc], f.radii[j]
            else:  # antiparallel walls: the free band between them
                c0, c1, p0, p1, normal, radius = wa, wb, ya, yb, f.normals[i - kc], 0.0
            g0, g1 = float((c0 - p0) @ normal) - radius, float((c1 - p1) @ normal) - radius
            gap, t = (g0, a) if g0 <= g1 else (g1, b)
        if gap < best:
            best, when = gap, float(t)
    return best, when


def moving_obstacle_problems(field: ObstacleField, dt: float, t_end: float) -> list[str]:
    """Violations of the validity condition (S6) of the filter: one message per pair.

    A moving obstacle ``i`` must move less per step (``v_i dt``, ``v_i`` its
    largest speed, along the normal for a wall) than its smallest surface gap to
    every other obstacle ``j`` over [0, t_end]. Obstacles at rest need nothing.

    Parameters
    ----------
    field : ObstacleField
        Circles and walls (the filter's shapes); paths at rest or piecewise linear.
    dt : float
        Step, s.
    t_end : float
        Last time at which the filter reads obstacle positions (``t_final + 2 dt``).

    Returns
    -------
    list of str
        Empty when the condition holds. Each message names both obstacles and the numbers.
    """
    kc = len(field.circle_paths)
    paths = list(field.circle_paths) + list(field.wall_paths)
    names = field.names
    problems = []
    for i, path in enumerate(paths):
        speed = _max_speed(path, t_end, None if i < kc else field.normals[i - kc])
        if speed == 0.0:
            continue
        step = speed * dt
        for j in range(len(paths)):
            if j == i:
                continue
            gap, when = surface_gap_minimum(field, i, j, t_end)
            if step < gap:
                continue
            if gap == -math.inf:
                problems.append(
                    f"obstacles.{names[i]} moves (up to {step:.4g} m per step) and obstacles.{names[j]} is a wall that is not "
                    f"antiparallel to it, so the two obstacles intersect: an agent between them can be squeezed; with "
                    f"obstacles.safety = \"cbf\" a moving obstacle must keep a surface gap to every other obstacle larger than its "
                    f"step (docs/obstacles.md, \"Safety filter\", eq. S6)"
                )
                continue
            fix = f"lower simulation.dt below {gap / speed:.4g} s, slow the obstacle, or move them apart" if gap > 0 else "move them apart"
            problems.append(
                f"obstacles.{names[i]} moves up to {step:.4g} m per step (speed {speed:.4g} m/s × simulation.dt = {dt:g} s) "
                f"but its surface gap to obstacles.{names[j]} falls to {gap:.4g} m (t = {when:.4g} s); with obstacles.safety = "
                f"\"cbf\" each moving obstacle must move less per step than its gap to every other obstacle (docs/obstacles.md, "
                f"\"Safety filter\", eq. S6): {fix}"
            )
    return problems
