"""The obstacle safety filter (flockform.terms.safety), the step-stability check and the layout checks."""

from __future__ import annotations

import math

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
from flockform.leader import Stationary, StationaryThenConstant
from flockform.scenario.features.obstacle_checks import blocked_arcs, layout_problems, polygon_fits, step_stability_warning
from flockform.obstacles import CircleConfig, ObstacleField, ObstaclesConfig, WallConfig
from flockform.params import BatchParams, ControllerParams, Gains
from flockform.terms.safety import SafetyFilter, barrier_decay, safe_acceleration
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


def test_safety_filter_with_a_moving_obstacle_is_a_warning():
    cfg = parse_config({"obstacles": {"safety": "cbf", "circles": [{"radius": 1.0, "path": {"times": [0.0, 10.0], "points": [[30.0, 0.0], [30.0, 5.0]]}}]}})
    _, warnings = layout_problems(cfg)
    assert any("obstacles.circles[0] move" in w for w in warnings)
