"""The obstacle safety filter (flockform.terms.safety), the step-stability check and the layout checks."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from flockform.terms.beta import BetaSettings, BetaTerm
from flockform.scenario.config import ConfigError, parse_config
from flockform.engine import simulate
from flockform.terms.backends import default_terms
from flockform.formation import Formation
from flockform.leader import Stationary, StationaryThenConstant, Waypoints
from flockform.scenario.features.obstacle_checks import blocked_arcs, layout_problems, polygon_fits, step_stability_warning
from flockform.obstacles import CircleConfig, ObstacleField, ObstaclesConfig, WallConfig
from flockform.params import BatchParams, ControllerParams, Gains
from flockform.terms.safety import SafetyFilter, barrier_decay, moving_obstacle_problems, safe_acceleration, surface_gap_minimum
from flockform.scenario.builtin import get_config, scenario_data
from flockform.engine.stability import euler_dt_limit, spectral_radius, step_matrix
from flockform.state import State


def _run(field, q0, params, leader, dt, integrator, steps, safety, rate=2.0, d_L=5.0):
    B, N, _ = q0.shape
    formation = Formation.uniform(B, d_L, N)
    terms = [*default_terms(), BetaTerm(field, BetaSettings())]
    filters = [SafetyFilter(field, rate=rate)] if safety else []
    traj = simulate(State.at_rest(q0), params, leader, t_final=steps * dt, dt=dt, integrator=integrator,
                    formation=formation, terms=terms, filters=filters)
    return np.stack([field.clearance(traj.q[k], float(t)) for k, t in enumerate(traj.t)])


@st.composite
def layouts(draw):
    """Non-overlapping circles (and maybe a wall) in 2-D or 3-D, starts outside, a leader pulling through them."""
    dim = draw(st.sampled_from([2, 3]))
    n_circ = draw(st.integers(1, 4))
    centres, radii = [], []
    while len(centres) < n_circ:
        c = np.array([draw(st.floats(-12, 12)) for _ in range(dim)])
        r = draw(st.floats(0.3, 4.0))
        if all(np.linalg.norm(c - c2) > r + r2 + 0.05 for c2, r2 in zip(centres, radii)):
            centres.append(c)
            radii.append(r)
        else:
            break
    walls = []
    if draw(st.booleans()):
        normal = np.zeros(dim)
        normal[draw(st.integers(0, dim - 1))] = draw(st.sampled_from([-1.0, 1.0]))
        offset = draw(st.floats(10, 20))
        if all(float((c + normal * offset) @ normal) - r > 0.05 for c, r in zip(centres, radii)):
            walls.append((-normal * offset, normal))
    field = ObstacleField(
        circle_paths=tuple(Stationary(c) for c in centres),
        radii=np.array(radii),
        wall_paths=tuple(Stationary(p) for p, _ in walls),
        normals=np.array([n for _, n in walls]).reshape(-1, dim),
    )
    n_agents = draw(st.integers(3, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    q0 = rng.normal(0.0, 10.0, size=(2, n_agents, dim))
    # push every start outside every obstacle (by at least 0.01)
    for _ in range(50):
        clear = field.clearance(q0, 0.0)
        if np.all(clear > 0.01):
            break
        q0 = q0 + rng.normal(0.0, 3.0, size=q0.shape) * np.any(clear <= 0.01, axis=-1)[..., None]
    assume(np.all(field.clearance(q0, 0.0) > 0.01))
    # the leader sits at an obstacle's centre: the γ term pulls agents into it
    leader = np.array(centres[draw(st.integers(0, len(centres) - 1))])
    gains = Gains(
        c1_alpha=draw(st.floats(0.5, 20)), c2_alpha=draw(st.floats(0.1, 10)),
        c1_beta=draw(st.floats(0.1, 30)), c2_beta=draw(st.floats(0.1, 15)),
        c1_gamma=draw(st.floats(0.5, 40)), c2_gamma=draw(st.floats(0.1, 15)),
    )
    dt = draw(st.sampled_from([0.01, 0.05, 0.1, 0.3, 1.0]))
    integrator = draw(st.sampled_from(["euler", "semi-implicit"]))
    rate = draw(st.floats(0.1, 50.0))
    d_L = draw(st.floats(0.5, 8.0))
    return field, q0, BatchParams.from_params(ControllerParams(gains=gains), batch=2), Stationary(leader), dt, integrator, rate, d_L


@given(layouts())
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
def test_no_agent_is_ever_inside_an_obstacle_with_the_safety_filter(case):
    field, q0, params, leader, dt, integrator, rate, d_L = case
    clear = _run(field, q0, params, leader, dt, integrator, steps=60, safety=True, rate=rate, d_L=d_L)
    # The guarantee is exact up to floating-point rounding of the positions (~1e-16 (|q| + dt |p|));
    # runs that diverge (an unstable dt, flockform.engine.stability) to |q| ~ 1e14 exceed the 1e-3 m margin.
    assume(np.all(np.abs(clear) < 1e6))
    assert clear.min() > 0.0


def test_the_paper_beta_term_alone_lets_an_agent_in_where_the_filter_does_not():
    """Agents pulled onto a ring of radius 2 inside an obstacle of radius 3: the soft β term yields, the filter holds."""
    field = ObstacleField(circle_paths=(Stationary(np.array([0.0, 0.0])),), radii=np.array([3.0]), wall_paths=(), normals=np.zeros((0, 2)))
    q0 = np.array([[[8.0, 0.0], [0.0, 9.0], [-8.5, 0.5]]])
    params = BatchParams.from_params(ControllerParams(gains=Gains(c1_gamma=40.0)), batch=1)
    off = _run(field, q0, params, Stationary(np.zeros(2)), 0.1, "semi-implicit", 300, safety=False, d_L=2.0)
    on = _run(field, q0, params, Stationary(np.zeros(2)), 0.1, "semi-implicit", 300, safety=True, d_L=2.0)
    assert off.min() < 0.0
    assert on.min() > 0.0


def test_filter_keeps_the_nominal_acceleration_away_from_obstacles():
    field = ObstacleField(circle_paths=(Stationary(np.array([100.0, 0.0])),), radii=np.array([1.0]), wall_paths=(), normals=np.zeros((0, 2)))
    q0 = np.random.default_rng(0).normal(0.0, 5.0, size=(3, 5, 2))
    params = BatchParams.from_params(ControllerParams(), batch=3)
    leader = Stationary(np.zeros(2))
    kw = dict(t_final=5.0, dt=0.1, formation=Formation.uniform(3, 5.0, 5))
    plain = simulate(State.at_rest(q0), params, leader, terms=[*default_terms(), BetaTerm(field)], **kw)
    filtered = simulate(State.at_rest(q0), params, leader, terms=[*default_terms(), BetaTerm(field)], filters=[SafetyFilter(field)], **kw)
    assert np.array_equal(plain.q, filtered.q)


def test_safe_acceleration_by_hand():
    # one wall constraint u_y >= 2 from u_nom = (1, -10): the projection is (1, 2)
    u = safe_acceleration(np.array([[1.0, -10.0]]), np.array([[[0.0, 1.0]]]), np.array([[2.0]]), np.zeros((1, 2)), np.zeros(1))
    assert np.allclose(u, [[1.0, 2.0]])
    # a corner u_x >= 3, u_y >= 2 from (0, 0): (3, 2); a slack third constraint does not change it
    normals = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]])
    u = safe_acceleration(np.zeros((1, 2)), normals, np.array([[3.0, 2.0, -50.0]]), np.zeros((1, 2)), np.zeros(1))
    assert np.allclose(u, [[3.0, 2.0]])
    # contradictory constraints u_x >= 1 and u_x <= -1: the fallback
    u = safe_acceleration(np.zeros((1, 2)), np.array([[[1.0, 0.0], [-1.0, 0.0]]]), np.array([[1.0, 1.0]]), np.array([[7.0, 7.0]]), np.zeros(1))
    assert np.allclose(u, [[7.0, 7.0]])


@given(st.integers(0, 10_000), st.sampled_from([2, 3]), st.integers(1, 4))
@settings(max_examples=40, deadline=None)
def test_safe_acceleration_matches_a_general_qp_solver(seed, dim, k):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(k, dim))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    x_feasible = rng.normal(size=dim)  # the constraints hold at this point, so the set is not empty
    bounds = normals @ x_feasible - rng.uniform(0.0, 2.0, size=k)
    u_nom = rng.normal(0.0, 5.0, size=dim)
    ours = safe_acceleration(u_nom[None], normals[None], bounds[None], x_feasible[None], np.full(1, 1e-9))[0]
    ref = minimize(lambda u: np.sum((u - u_nom) ** 2), x_feasible, jac=lambda u: 2 * (u - u_nom), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda u: normals @ u - bounds, "jac": lambda u: normals}], options={"ftol": 1e-14, "maxiter": 500})
    assert np.all(normals @ ours - bounds >= -1e-8)
    assert np.sum((ours - u_nom) ** 2) <= np.sum((ref.x - u_nom) ** 2) + 1e-6


def test_barrier_decay():
    assert barrier_decay(2.0, 0.1) == pytest.approx(1 - math.exp(-0.2))
    with pytest.raises(ValueError):
        barrier_decay(0.0, 0.1)


def test_safety_config_fields_are_validated():
    base = {"obstacles": {"circles": [{"center": [30.0, 0.0], "radius": 1.0}], "safety": "cbf"}}
    assert parse_config(base).obstacles.safety == "cbf"
    with pytest.raises(ConfigError, match="obstacles.safety_rate"):
        parse_config({"obstacles": {**base["obstacles"], "safety_rate": 0.0}})
    with pytest.raises(ConfigError, match="obstacles.safety"):
        parse_config({"obstacles": {**base["obstacles"], "safety": "hard"}})


@pytest.mark.parametrize("name", ["obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling"])
def test_shipped_obstacle_scenarios_turn_the_safety_filter_on(name):
    assert scenario_data(name)["obstacles"]["safety"] == "cbf"


# --- step stability -------------------------------------------------------------------------------


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("c, k", [(11.2, 100.0), (8.0, 10.0), (2.0, 30.0), (10.0, 0.0)])
def test_step_matrix_agrees_with_the_single_mode_limit(integrator, c, k):
    """The matrix map of one mode loses stability exactly at the closed-form limit of euler_dt_limit."""
    dt = euler_dt_limit(c, k, integrator)
    rho = lambda h: spectral_radius(step_matrix(np.array([[-k]]), np.array([[-c]]), h, integrator))
    assert rho(0.99 * dt) <= 1.0 + 1e-12 < rho(1.01 * dt)


def test_semi_implicit_flip_limit_by_hand():
    # k dt² + 2 c dt = 4 with c = 11.2, k = 100: dt = (−11.2 + sqrt(11.2² + 400)) / 100
    assert euler_dt_limit(11.2, 100.0, "semi-implicit") == pytest.approx((-11.2 + math.sqrt(11.2**2 + 400)) / 100)


def test_moving_leader_gains_flip_at_the_papers_step():
    cfg = get_config("obstacles-moving-leader", {"simulation.dt": 0.1})
    message = step_stability_warning(cfg)
    assert message is not None and "simulation.dt = 0.1" in message
    assert step_stability_warning(get_config("obstacles-moving-leader", {"simulation.dt": 0.05})) is None


# --- layout checks --------------------------------------------------------------------------------


def _cfg(circles, leader=None, n=10):
    return parse_config({"agents": {"n": n}, "leader": leader or {"kind": "stationary", "origin": [0.0, 0.0]},
                         "obstacles": {"circles": circles}})


def test_blocked_arc_by_hand():
    # circle at distance 5 with R = 1 cuts the d_L = 5 circle over 2·acos((25 + 25 − 1)/50)
    arcs = blocked_arcs(np.zeros(2), 5.0, _cfg([{"center": [5.0, 0.0], "radius": 1.0}]))
    assert len(arcs) == 1 and arcs[0][1] == pytest.approx(0.0)
    assert arcs[0][2] == pytest.approx(math.acos(49 / 50))
    assert polygon_fits(arcs, 10)  # 23.0° < 36°


def test_obstacle_cutting_the_circle_of_a_resting_leader_is_an_error_or_a_warning():
    errors, warnings = layout_problems(_cfg([{"center": [5.0, 0.0], "radius": 1.0}]))
    assert not errors and len(warnings) == 1 and "obstacles.circles[0]" in warnings[0]
    # R = 3: 2·acos(41/50) = 69.8° > 36°, no rotation of the decagon fits
    errors, _ = layout_problems(_cfg([{"center": [5.0, 0.0], "radius": 3.0}]))
    assert len(errors) == 1 and "obstacles.circles[0]" in errors[0] and "69.8°" in errors[0]
    # the leader inside an obstacle that holds the whole circle
    errors, _ = layout_problems(_cfg([{"center": [1.0, 0.0], "radius": 7.0}]))
    assert errors and "360.0°" in errors[0]


def test_obstacle_on_the_moving_leaders_path_is_a_warning():
    leader = {"kind": "stationary-then-constant", "origin": [0.0, 0.0], "velocity": [1.0, 0.0], "t0": 10.0}
    errors, warnings = layout_problems(_cfg([{"center": [30.0, 1.0], "radius": 2.0}], leader))
    assert not errors and len(warnings) == 1
    assert "contains the leader's path" in warnings[0] and "t = 40.0 s" in warnings[0]


def test_run_refuses_a_layout_where_the_formation_cannot_exist():
    from flockform.scenario.runner import run_scenario

    cfg = _cfg([{"center": [5.0, 0.0], "radius": 3.0}])
    with pytest.raises(ConfigError, match=r"obstacles.circles\[0\]"):
        run_scenario(cfg, seeds=[0], overrides={"simulation.t_final": 1.0, "agents.init_std": 0.5})




# --- moving obstacles (eqs. S5, S6 of docs/obstacles.md) ------------------------------------------


def _moving_field(circles, walls=()):
    """``circles``: (path, R); ``walls``: (path, normal)."""
    dim = circles[0][0].dim if circles else walls[0][0].dim
    return ObstacleField(
        circle_paths=tuple(c for c, _ in circles), radii=np.array([r for _, r in circles], dtype=float),
        wall_paths=tuple(w for w, _ in walls), normals=np.array([n for _, n in walls], dtype=float).reshape(-1, dim),
    )


@st.composite
def moving_layouts(draw):
    """Circles/spheres and maybe a wall, some moving fast across the agents, or one sweeping them onto another; eq. S6 holds."""
    dim = draw(st.sampled_from([2, 3]))
    dt = draw(st.sampled_from([0.01, 0.05, 0.1, 0.3, 1.0]))
    steps = 50
    t_run = steps * dt

    def point(lo=-14.0, hi=14.0):
        return np.array([draw(st.floats(lo, hi)) for _ in range(dim)])

    def path():
        kind = draw(st.sampled_from(["rest", "line", "loop"]))
        if kind == "rest":
            return Stationary(point())
        if kind == "line":  # across the field, within the run (fractions of its length)
            t0, t1 = sorted(draw(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2, unique=True)))
            assume(t1 - t0 > 0.05)
            return Waypoints(np.array([t0, t1]) * t_run, np.array([point(), point()]))
        # a loop: 12 waypoints on a circle of radius rho, one or more turns per run
        centre, rho, turns = point(-6.0, 6.0), draw(st.floats(1.0, 10.0)), draw(st.floats(0.5, 3.0))
        ang = np.linspace(0.0, 2 * np.pi * turns, 12 * max(1, int(math.ceil(turns))) + 1)
        pts = np.tile(centre, (len(ang), 1))
        pts[:, 0] += rho * np.cos(ang)
        pts[:, 1] += rho * np.sin(ang)
        return Waypoints(np.linspace(0.0, t_run, len(ang)), pts)

    squeeze = draw(st.booleans())
    if squeeze:
        # circle A moves in a straight line onto circle B at rest and stops a small multiple of its step short of it;
        # the agents start between them: A sweeps them against B (eq. S3 then often has no solution: the fallback S5)
        r_a, r_b, length = draw(st.floats(0.5, 3.0)), draw(st.floats(0.5, 3.0)), draw(st.floats(6.0, 16.0))
        c_b, u = point(-3.0, 3.0), np.array([draw(st.floats(-1.0, 1.0)) for _ in range(dim)])
        assume(np.linalg.norm(u) > 0.1)
        u /= np.linalg.norm(u)
        t0, t1 = sorted(draw(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2, unique=True)))
        assume(t1 - t0 > 0.1)
        factor = draw(st.floats(1.01, 3.0))
        step = length / ((t1 - t0) * steps + factor)  # A stops at a surface gap of factor · step to B
        ends = np.array([c_b + u * (r_a + r_b + length), c_b + u * (r_a + r_b + factor * step)])
        circles = [(Waypoints(np.array([t0, t1]) * t_run, ends), r_a), (Stationary(c_b), r_b)]
        if draw(st.booleans()):  # a second obstacle at rest beside B: a pocket between them
            side = np.zeros(dim)
            side[0], side[1] = -u[1], u[0]
            side /= max(np.linalg.norm(side), 1e-12)
            r_c = draw(st.floats(0.5, 3.0))
            circles.append((Stationary(c_b + side * (r_b + r_c + draw(st.floats(0.05, 3.0)))), r_c))
    else:
        circles = [(path(), draw(st.floats(0.3, 3.0))) for _ in range(draw(st.integers(1, 4)))]
    walls = []
    if not squeeze and draw(st.booleans()):
        axis, sign = draw(st.integers(0, dim - 1)), draw(st.sampled_from([-1.0, 1.0]))
        normal = np.zeros(dim)
        normal[axis] = sign
        far, near = -sign * draw(st.floats(12.0, 25.0)), -sign * draw(st.floats(0.0, 12.0))
        a, b = np.zeros(dim), np.zeros(dim)
        a[axis], b[axis] = far, near
        walls.append((Waypoints(np.array([0.0, 0.8]) * t_run, np.array([a, b])) if draw(st.booleans()) else Stationary(a), normal))
    field = _moving_field(circles, walls)
    assume(not moving_obstacle_problems(field, dt, t_run + 2 * dt))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    n_agents = draw(st.integers(3, 6))
    if squeeze:  # along the corridor between A's start and B
        along = rng.uniform(r_b + 0.1, r_b + length, size=(2, n_agents, 1))
        q0 = c_b + along * u + rng.normal(0.0, draw(st.sampled_from([0.0, 0.7])), size=(2, n_agents, dim))  # 0: on A's line
    else:
        q0 = rng.normal(0.0, 6.0, size=(2, n_agents, dim))
    integrator = draw(st.sampled_from(["euler", "semi-implicit"]))
    starts = [0.0, dt] if integrator == "euler" else [0.0]  # euler's first anchor q_1 = q_0 (at rest) at t = dt
    for _ in range(50):
        bad = np.any([np.any(field.clearance(q0, t) <= 0.01, axis=-1) for t in starts], axis=0)
        if not bad.any():
            break
        q0 = q0 + rng.normal(0.0, 3.0, size=q0.shape) * bad[..., None]
    assume(all(np.all(field.clearance(q0, t) > 0.01) for t in starts))
    # the γ term pulls agents into an obstacle (into B when squeezing)
    leader = circles[1 if squeeze else draw(st.integers(0, len(circles) - 1))][0].position(0.0)
    gains = Gains(
        c1_alpha=draw(st.floats(0.5, 20)), c2_alpha=draw(st.floats(0.1, 10)),
        c1_beta=draw(st.floats(0.1, 30)), c2_beta=draw(st.floats(0.1, 15)),
        c1_gamma=draw(st.floats(0.5, 40)), c2_gamma=draw(st.floats(0.1, 15)),
    )
    params = BatchParams.from_params(ControllerParams(gains=gains), batch=2)
    return field, q0, params, Stationary(leader), dt, integrator, draw(st.floats(0.1, 50.0)), draw(st.floats(0.5, 8.0)), steps


@given(moving_layouts())
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
def test_no_agent_is_ever_inside_a_moving_obstacle_with_the_safety_filter(case):
    field, q0, params, leader, dt, integrator, rate, d_L, steps = case
    clear = _run(field, q0, params, leader, dt, integrator, steps=steps, safety=True, rate=rate, d_L=d_L)  # every step recorded
    assert clear.shape[0] == steps + 1
    assume(np.all(np.abs(clear) < 1e6))  # as in the test above: runs that diverge are discarded
    assert clear.min() > 0.0


def _overrun_case():
    """Circle A (R = 1) moves 1 m per step onto the agent at the origin, circle B (R = 1) rests at (3, 0)."""
    a = Waypoints(np.array([0.0, 0.1]), np.array([[-1.5, 0.0], [-0.5, 0.0]]))
    return _moving_field([(a, 1.0), (Stationary(np.array([3.0, 0.0])), 1.0)])


def test_fallback_moves_with_the_obstacle_that_covers_the_anchor():
    """Eq. S3 asks x_1 >= 0.5 + m (A) and x_1 <= 2 − s_B with s_B = m + (1 − λ)(2 − m) ≈ 1.64 (B): no common point.

    Stopping leaves the agent 0.5 inside A; moving with A puts it at (1, 0), 0.5 from A's surface
    (as at t = 0) and 1 from B's.
    """
    field = _overrun_case()
    filt = SafetyFilter(field, rate=2.0, margin=1e-3)
    assert np.allclose(filt.displacements(0.1, 0.1), [[1.0, 0.0], [0.0, 0.0]])
    assert np.allclose(filt.fallback_shift(np.zeros((1, 2)), 0.1, 0.1), [[1.0, 0.0]])
    q = np.zeros((1, 1, 2))
    ctx = SimpleNamespace(q=q, p=np.zeros_like(q), t=0.0, active=np.ones((1, 1), dtype=bool))  # the fields the filter reads
    u = filt(ctx, np.zeros_like(q), 0.1, "semi-implicit")
    x = q + 0.1 * (0.1 * u)  # semi-implicit from rest
    assert np.allclose(x, [[[1.0, 0.0]]])
    assert np.allclose(field.clearance(x, 0.1), [[[0.5, 1.0]]])


def test_fallback_with_obstacles_at_rest_is_the_stop_bit_for_bit():
    field = ObstacleField(circle_paths=(Stationary(np.array([0.0, 0.0])),), radii=np.array([1.0]), wall_paths=(Stationary(np.array([0.0, -5.0])),), normals=np.array([[0.0, 1.0]]))
    z = np.random.default_rng(1).normal(size=(7, 2))
    p = np.random.default_rng(2).normal(size=(7, 2))
    filt = SafetyFilter(field)
    assert not np.any(filt.displacements(3.0, 0.1))
    assert np.array_equal(-p / 0.1 + filt.fallback_shift(z, 3.0, 0.1) / 0.01, -p / 0.1)


def test_surface_gap_minimum_by_hand():
    # circle 1 (R = 1) passes circle 0 (R = 1, at the origin) along y = 3 at 2 m/s: centre distance 3 at t = 5, gap 1
    moving = Waypoints(np.array([0.0, 10.0]), np.array([[-10.0, 3.0], [10.0, 3.0]]))
    field = _moving_field([(Stationary(np.zeros(2)), 1.0), (moving, 1.0)])
    gap, t = surface_gap_minimum(field, 1, 0, 20.0)
    assert gap == pytest.approx(1.0) and t == pytest.approx(5.0)
    # a wall y >= −4 and a circle of R = 1 falling from y = 6 to y = −1 by t = 7: gap 6 − 4 − 1 ... −1 + 4 − 1 = 2 at t = 7
    wall = _moving_field([(Waypoints(np.array([0.0, 7.0]), np.array([[0.0, 6.0], [0.0, -1.0]])), 1.0)], [(Stationary(np.array([0.0, -4.0])), [0.0, 1.0])])
    assert surface_gap_minimum(wall, 0, 1, 10.0) == pytest.approx((2.0, 7.0))
    # antiparallel walls y >= −5 and y <= 5 − 0.3 t (t <= 10): band 10 − 0.3 t, smallest 7 at t = 10
    band = _moving_field([], [(Stationary(np.array([0.0, -5.0])), [0.0, 1.0]), (Waypoints(np.array([0.0, 10.0]), np.array([[0.0, 5.0], [0.0, 2.0]])), [0.0, -1.0])])
    assert surface_gap_minimum(band, 1, 0, 30.0) == pytest.approx((7.0, 10.0))
    # walls that are not antiparallel intersect
    corner = _moving_field([], [(Stationary(np.zeros(2)), [0.0, 1.0]), (Stationary(np.zeros(2)), [1.0, 0.0])])
    assert surface_gap_minimum(corner, 0, 1, 1.0)[0] == -math.inf


def _moving_cfg(dt, walls=()):
    return parse_config({
        "simulation": {"dt": dt, "t_final": 30.0},
        "obstacles": {"safety": "cbf", "walls": list(walls), "circles": [
            {"center": [0.0, 0.0], "radius": 1.0},
            {"radius": 1.0, "path": {"times": [0.0, 10.0], "points": [[-10.0, 3.0], [10.0, 3.0]]}},
        ]},
    })


def test_moving_obstacle_closer_than_its_step_to_another_is_refused_with_the_numbers():
    """Circle 1 moves 2 m/s and passes circle 0 with a surface gap of 1 m: dt = 0.4 is valid, dt = 0.6 (1.2 m per step) is not."""
    assert _moving_cfg(0.4).obstacles.safety == "cbf"
    with pytest.raises(ConfigError) as err:
        _moving_cfg(0.6)
    msg = str(err.value)
    assert "obstacles.circles[1] moves up to 1.2 m per step" in msg and "obstacles.circles[0] falls to 1 m (t = 5 s)" in msg
    assert "lower simulation.dt below 0.5 s" in msg
    # without the filter nothing is required
    parse_config({"simulation": {"dt": 0.6}, "obstacles": {"circles": [
        {"center": [0.0, 0.0], "radius": 1.0}, {"radius": 1.0, "path": {"times": [0.0, 10.0], "points": [[-10.0, 3.0], [10.0, 3.0]]}}]}})


def test_moving_obstacle_next_to_a_wall_it_is_not_parallel_to_is_refused():
    with pytest.raises(ConfigError, match=r"obstacles.walls\[1\] is a wall that is not antiparallel"):
        parse_config({"obstacles": {"safety": "cbf", "walls": [
            {"normal": [0.0, 1.0], "path": {"times": [0.0, 10.0], "points": [[0.0, -9.0], [0.0, -5.0]]}},
            {"normal": [1.0, 0.0], "point": [-20.0, 0.0]},
        ]}})


def test_euler_first_anchor_is_checked_at_t_dt():
    from flockform.scenario.features.obstacles import check_initial_clearance

    # the circle (R = 1) reaches the agent at (2, 0) by t = dt = 0.1
    field = _moving_field([(Waypoints(np.array([0.0, 0.1]), np.array([[0.0, 0.0], [2.0, 0.0]])), 1.0)])
    q = np.array([[[2.0, 0.0]]])
    check_initial_clearance(field, q, [7])  # semi-implicit: only the start
    with pytest.raises(ConfigError, match=r"agent 0 of seed 7 is inside the obstacle at t = dt = 0.1 s"):
        check_initial_clearance(field, q, [7], np.zeros_like(q), 0.1)
