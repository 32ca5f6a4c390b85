"""Pre-run checks of obstacle scenarios: infeasible layouts and an unstable step size.

* :func:`layout_problems` compares each obstacle at rest with the leader's
  reference trajectory. Where the leader **stands still** (the whole run for a
  ``stationary`` leader, ``[0, t0]`` for ``stationary-then-constant``, before
  the first and after the last waypoint time for ``waypoints``), the desired
  circle of radius d_L around it must hold the N vertices of the polygon (eq. 8)
  outside every obstacle. The N vertices are ``2π/N`` apart and the polygon may
  turn, so it exists iff some rotation puts every vertex outside the arcs of the
  circle that lie inside obstacles. If none does, the formation cannot exist
  there: an **error**. If the circle is cut but a rotation exists, or if the
  leader's path passes through an obstacle while it moves, a **warning**.
  The arc test is 2-D (in 3-D only a leader inside an obstacle is reported).
* :func:`step_stability_warning` linearises the α and γ terms of eq. 4 at the
  formed polygon and warns when one step of the configured integrator is
  unstable there (:mod:`flockform.engine.stability`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...engine.stability import largest_stable_dt, spectral_radius, step_matrix
from ...formation import Formation
from ...geometry import polygon_spacing
from ...params import BatchParams
from ...terms.backends import default_terms
from ...terms.control import StepContext

if TYPE_CHECKING:  # annotations only: the config imports the features' table models
    from ..config import ScenarioConfig

__all__ = ["layout_problems", "rest_positions", "blocked_arcs", "polygon_fits", "polygon_jacobians", "step_stability_warning"]


def rest_positions(cfg: ScenarioConfig) -> list[tuple[np.ndarray, str]]:
    """Positions where the leader stands still during the run, with a description of when.

    Parameters
    ----------
    cfg : ScenarioConfig
        The scenario; its ``[leader]`` table is read.
    """
    lead, t_final = cfg.leader, cfg.simulation.t_final
    if lead.kind == "stationary":
        return [(np.array(lead.origin, dtype=float), f"the whole run (leader at rest at {lead.origin})")]
    if lead.kind == "stationary-then-constant":
        if lead.t0 <= 0 or all(v == 0 for v in lead.velocity):
            return [] if lead.t0 <= 0 else [(np.array(lead.origin, dtype=float), f"the whole run (leader at rest at {lead.origin})")]
        return [(np.array(lead.origin, dtype=float), f"t in [0, {min(lead.t0, t_final):g}] s (leader at rest at {lead.origin})")]
    if lead.kind != "waypoints" or not lead.times:
        return []  # other leader paths: no rest position is known in advance
    out = []
    if lead.times[0] > 0 or len(lead.times) == 1:
        out.append((np.array(lead.points[0], dtype=float), f"t in [0, {min(lead.times[0], t_final):g}] s (leader at rest at {lead.points[0]})"))
    if lead.times[-1] < t_final and len(lead.times) > 1:
        out.append((np.array(lead.points[-1], dtype=float), f"t >= {lead.times[-1]:g} s (leader at rest at {lead.points[-1]})"))
    return out


def _moving_segments(cfg: ScenarioConfig) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Straight pieces ``(start, end, t_start, t_end)`` of the leader's path while it moves, up to t_final."""
    lead, t_final = cfg.leader, cfg.simulation.t_final
    if lead.kind == "stationary-then-constant" and lead.t0 < t_final and any(v != 0 for v in lead.velocity):
        o, v = np.array(lead.origin, dtype=float), np.array(lead.velocity, dtype=float)
        return [(o, o + (t_final - lead.t0) * v, lead.t0, t_final)]
    if lead.kind == "waypoints" and lead.times:
        pts, ts = np.array(lead.points, dtype=float), list(lead.times)
        return [(pts[k], pts[k + 1], ts[k], ts[k + 1]) for k in range(len(ts) - 1) if ts[k] < t_final]
    return []


def blocked_arcs(leader: np.ndarray, radius: float, cfg: ScenarioConfig) -> list[tuple[str, float, float, float]]:
    """Arcs of the circle (centre ``leader``, 2-D) inside obstacles at rest: ``(name, centre angle, half width, depth)``.

    A circle with centre y, radius R at distance D from the leader covers the
    angles within ``θ`` of the direction to y, ``cos θ = (d_L² + D² − R²)/(2 d_L D)``;
    a wall at signed distance h covers those within ``arccos(h/d_L)`` of its
    inward normal. ``depth`` is how far the circle reaches into the obstacle
    (``R − |D − d_L|`` for a circle, ``d_L − h`` for a wall). A half width of
    ``π`` means the whole circle is inside.

    Parameters
    ----------
    leader : ndarray, shape (2,)
        The leader's rest position (centre of the circle).
    radius : float
        Radius of the circle, d_L.
    cfg : ScenarioConfig
        A scenario with an ``[obstacles]`` table.
    """
    arcs = []
    obs = cfg.obstacles
    for k, c in enumerate(obs.circles):
        if c.center is None:
            continue
        rel = np.array(c.center, dtype=float)[:2] - leader[:2]
        D = float(np.linalg.norm(rel))
        if D + radius <= c.radius:
            arcs.append((f"circles[{k}] (centre {c.center}, R = {c.radius:g})", 0.0, math.pi, radius + c.radius - D))
            continue
        if abs(D - radius) >= c.radius:
            continue
        cos_t = (radius**2 + D**2 - c.radius**2) / (2 * radius * D)
        arcs.append((f"circles[{k}] (centre {c.center}, R = {c.radius:g})", math.atan2(rel[1], rel[0]), math.acos(max(-1.0, min(1.0, cos_t))), c.radius - abs(D - radius)))
    for k, w in enumerate(obs.walls):
        if w.point is None:
            continue
        n = w.unit_normal[:2]
        h = float((leader[:2] - np.array(w.point, dtype=float)[:2]) @ n)
        if h >= radius:
            continue
        half = math.pi if h <= -radius else math.acos(h / radius)
        arcs.append((f"walls[{k}] (point {w.point}, normal {w.normal})", math.atan2(-n[1], -n[0]), half, radius - h))
    return arcs


def polygon_fits(arcs: list[tuple[str, float, float, float]], n_agents: int, samples: int = 3600) -> bool:
    """Whether some rotation of the regular N-gon puts every vertex outside every arc.

    Rotations are tried on a grid of ``samples`` angles in ``[0, 2π/N)``.

    Parameters
    ----------
    arcs : list of tuple
        The blocked arcs of :func:`blocked_arcs`.
    n_agents : int
        N, the polygon's vertex count.
    samples : int
        Number of rotations tried (default 3600).
    """
    phase = np.linspace(0.0, 2 * math.pi / n_agents, samples, endpoint=False)
    vertices = phase[:, None] + 2 * math.pi * np.arange(n_agents) / n_agents  # (S, N)
    free = np.ones(samples, dtype=bool)
    for _, centre, half, _ in arcs:
        off = np.abs((vertices - centre + math.pi) % (2 * math.pi) - math.pi)
        free &= np.all(off >= half, axis=1)
    return bool(free.any())


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Distance from p to the segment a–b and the segment parameter in [0, 1] of the closest point."""
    ab = b - a
    L2 = float(ab @ ab)
    s = 0.0 if L2 == 0 else float(np.clip((p - a) @ ab / L2, 0.0, 1.0))
    return float(np.linalg.norm(a + s * ab - p)), s


def layout_problems(cfg: ScenarioConfig) -> tuple[list[str], list[str]]:
    """Errors (the formation cannot exist) and warnings for the obstacles at rest of ``cfg``.

    Parameters
    ----------
    cfg : ScenarioConfig
        A scenario with an ``[obstacles]`` table.

    Returns
    -------
    errors, warnings : list of str
        Each message names the obstacle (``obstacles.circles[k]``) and the numbers.
    """
    errors: list[str] = []
    warnings: list[str] = []
    if cfg.obstacles is None:
        return errors, warnings
    d_L, n = cfg.shape.d_L, cfg.agents.n
    d = float(polygon_spacing(n, d_L))
    for leader, when in rest_positions(cfg):
        if cfg.agents.dim == 3:
            for k, c in enumerate(cfg.obstacles.circles):
                if c.center is not None and np.linalg.norm(leader - np.array(c.center)) < c.radius:
                    errors.append(f"obstacles.circles[{k}] (centre {c.center}, R = {c.radius:g}) contains the leader during {when}")
            continue
        arcs = blocked_arcs(leader, d_L, cfg)
        if not arcs:
            continue
        parts = ", ".join(f"obstacles.{name} covers {math.degrees(2 * half):.1f}° of it ({depth:.3g} m deep)" for name, _, half, depth in arcs)
        head = f"the desired circle (radius d_L = {d_L:g} around {leader.tolist()}) during {when}: {parts}"
        if polygon_fits(arcs, n):
            warnings.append(f"{head}; the {n}-gon (vertex spacing {360 / n:.1f}°, d = {d:.4g}) fits only at some rotations and the β term keeps agents d′ off the obstacle, so it may not form")
        else:
            errors.append(f"{head}; no rotation of the {n}-gon (vertex spacing {360 / n:.1f}°) keeps every vertex outside: the formation cannot exist there")
    for a, b, t_a, t_b in _moving_segments(cfg):
        for k, c in enumerate(cfg.obstacles.circles):
            if c.center is None:
                continue
            y = np.array(c.center, dtype=float)
            dist, s = _segment_distance(y, a, b)
            if dist < c.radius:
                t_hit = t_a + s * (t_b - t_a)
                enclose = "the ring encloses it" if c.radius + dist < d_L else f"R + {dist:.3g} >= d_L = {d_L:g}, so the ring cannot enclose it and agents are pushed off the circle"
                warnings.append(
                    f"obstacles.circles[{k}] (centre {c.center}, R = {c.radius:g}) contains the leader's path: the leader passes "
                    f"{dist:.3g} m from its centre at t = {t_hit:.1f} s; {enclose}"
                )
    return errors, warnings


def polygon_jacobians(cfg: ScenarioConfig, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``∂u/∂q`` and ``∂u/∂p`` of the α + γ terms of eq. 4 at the formed polygon, by central differences.

    The polygon is the regular N-gon of radius d_L (eq. 8) around a leader at
    rest at the origin, every agent at rest (the same relative state as a ring
    following a leader at constant velocity). The 4·N·D perturbed states are
    evaluated as one batch.

    Parameters
    ----------
    cfg : ScenarioConfig
        The scenario (gains, shape, N, D, law).
    h : float
        Step of the central differences (default 1e-6).

    Returns
    -------
    jac_q, jac_p : ndarray, shape (N·D, N·D)
    """
    n, dim, d_L = cfg.agents.n, cfg.agents.dim, cfg.shape.d_L
    ang = 2 * math.pi * np.arange(n) / n
    q0 = np.zeros((n, dim))
    q0[:, 0], q0[:, 1] = d_L * np.cos(ang), d_L * np.sin(ang)
    m = n * dim
    eye = np.eye(m).reshape(m, n, dim)
    q = np.concatenate([q0 + h * eye, q0 - h * eye, np.broadcast_to(q0, (2 * m, n, dim))])
    p = np.concatenate([np.zeros((2 * m, n, dim)), h * eye, -h * eye])
    B = 4 * m
    params = BatchParams.from_params(cfg.controller_params, batch=B)
    ctx = StepContext(q=q, p=p, sensed=np.ones((B, n), dtype=bool), active=np.ones((B, n), dtype=bool), t=0.0,
                      q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=params, formation=Formation.uniform(B, d_L, n))
    u = sum(term(ctx) for term in default_terms("dense", cfg.model.options)).reshape(B, m)
    jac_q = ((u[:m] - u[m : 2 * m]) / (2 * h)).T
    jac_p = ((u[2 * m : 3 * m] - u[3 * m :]) / (2 * h)).T
    return jac_q, jac_p


def step_stability_warning(cfg: ScenarioConfig) -> str | None:
    """A warning when one integration step is unstable at the formed polygon, else None.

    Parameters
    ----------
    cfg : ScenarioConfig
        The scenario (its ``simulation.dt`` and integrator are checked).
    """
    jac_q, jac_p = polygon_jacobians(cfg)
    sim = cfg.simulation
    rho = spectral_radius(step_matrix(jac_q, jac_p, sim.dt, sim.integrator))
    if rho <= 1.0 + 1e-9:
        return None
    limit = largest_stable_dt(jac_q, jac_p, sim.integrator, dt_max=sim.dt)
    return (
        f"simulation.dt = {sim.dt:g} s is above the largest stable step {limit:.4g} s of the {sim.integrator} integrator for the α + γ "
        f"terms at the formed polygon with these gains (spectral radius {rho:.4f} > 1): the formation ends in an oscillation "
        f"instead of settling; use simulation.dt <= {limit:.3g}"
    )
