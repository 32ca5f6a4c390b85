"""β-agents (OS06 eqs. 39–40), the β term of eq. 4, obstacle configs and the obstacle scenarios."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flockform.terms.beta import BetaSettings, BetaTerm
from flockform.scenario.config import ConfigError, parse_config
from flockform.terms.control import StepContext
from flockform.formation import Formation
from flockform.leader import Stationary, Waypoints
from flockform.obstacles import ObstacleField, ObstaclesConfig, project_circles, project_walls
from flockform.params import BatchParams, ControllerParams
from flockform.scenario.runner import run_scenario
from flockform.scenario.builtin import scenario_data

coords = st.floats(-20, 20, allow_nan=False)


def _vec(draw, dim):
    return np.array([draw(coords) for _ in range(dim)])


@st.composite
def circle_case(draw):
    dim = draw(st.sampled_from([2, 3]))
    centre, q, p, v = (_vec(draw, dim) for _ in range(4))
    radius = draw(st.floats(0.1, 5.0))
    if np.linalg.norm(q - centre) < 1e-3:
        q = centre + 1.0
    return q, p, centre, v, radius


@given(circle_case())
@settings(max_examples=60, deadline=None)
def test_circle_projection_is_the_closest_surface_point_and_p_hat_is_tangent(case):
    q, p, centre, v, radius = case
    q_hat, p_hat = project_circles(q[None, None], p[None, None], centre[None], v[None], np.array([radius]))
    q_hat, p_hat = q_hat[0, 0, 0], p_hat[0, 0, 0]
    # on the surface
    assert np.linalg.norm(q_hat - centre) == pytest.approx(radius, rel=1e-9)
    # on the ray from the centre through the agent: the closest surface point
    a = (q - centre) / np.linalg.norm(q - centre)
    assert np.allclose(q_hat, centre + radius * a, atol=1e-9)
    # relative velocity is tangent to the surface at q_hat
    assert np.dot(p_hat - v, a) == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(p).sum() + np.abs(v).sum()))


def test_circle_p_hat_is_the_time_derivative_of_q_hat():
    """p̂ = v + μP(p − v) equals d q̂/dt for an agent and an obstacle both moving."""
    q0, p = np.array([3.0, 1.0]), np.array([0.4, -1.3])
    y0, v = np.array([0.5, -0.5]), np.array([-0.7, 0.2])
    radius, h = 1.2, 1e-6

    def q_hat_at(t):
        qh, _ = project_circles((q0 + t * p)[None, None], p[None, None], (y0 + t * v)[None], v[None], np.array([radius]))
        return qh[0, 0, 0]

    _, p_hat = project_circles(q0[None, None], p[None, None], y0[None], v[None], np.array([radius]))
    fd = (q_hat_at(h) - q_hat_at(-h)) / (2 * h)
    assert np.allclose(p_hat[0, 0, 0], fd, atol=1e-6)


@given(st.sampled_from([2, 3]).flatmap(lambda d: st.tuples(*(st.lists(coords, min_size=d, max_size=d) for _ in range(5)))))
@settings(max_examples=60, deadline=None)
def test_wall_projection_is_the_foot_point_and_p_hat_is_tangent(vectors):
    q, p, point, v, normal = (np.array(x) for x in vectors)
    if np.linalg.norm(normal) < 1e-3:
        normal = np.ones_like(normal)
    a = normal / np.linalg.norm(normal)
    q_hat, p_hat = project_walls(q[None, None], p[None, None], point[None], v[None], a[None])
    q_hat, p_hat = q_hat[0, 0, 0], p_hat[0, 0, 0]
    scale = 1 + np.abs(q).sum() + np.abs(point).sum()
    assert np.dot(q_hat - point, a) == pytest.approx(0.0, abs=1e-9 * scale)  # on the plane
    assert np.allclose(np.cross(np.pad(q - q_hat, (0, 3 - len(q))), np.pad(a, (0, 3 - len(a)))), 0.0, atol=1e-9 * scale)  # along the normal
    assert np.dot(p_hat - v, a) == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(p).sum() + np.abs(v).sum()))  # tangent


def _context(q, p, d_L=5.0, n=10, params=None):
    q = np.asarray(q, dtype=float)
    B, N, D = q.shape
    prm = BatchParams.from_params(params or ControllerParams(), batch=B)
    return StepContext(
        q=q,
        p=np.asarray(p, dtype=float),
        sensed=np.ones((B, N), bool),
        active=np.ones((B, N), bool),
        t=0.0,
        q_r=np.zeros((B, D)),
        p_r=np.zeros((B, D)),
        params=prm,
        formation=Formation.uniform(B, d_L, n),
    )


def _one_circle(centre=(0.0, 0.0), radius=2.0):
    return ObstacleField((Stationary(np.array(centre, dtype=float)),), np.array([radius]), (), np.zeros((0, 2)))


def test_beta_term_is_zero_out_of_range_and_repulsive_in_range():
    field = _one_circle()
    d = 2 * np.sin(np.pi / 10) * 5.0  # eq. 8: 3.0902
    d_prime = 0.6 * d
    far = 2.0 + d_prime + 0.01
    near = 2.0 + 0.5 * d_prime
    q = np.array([[[far, 0.0], [0.0, -far], [near, 0.0], [0.0, near]]])
    p = np.array([[[1.0, 0.3], [0.2, 1.0], [-0.5, 0.0], [0.0, 0.0]]])
    u = BetaTerm(field, BetaSettings())(_context(q, p))
    assert np.all(u[0, :2] == 0.0)
    assert u[0, 2, 0] > 0  # pushed outward (+x)
    assert u[0, 3, 1] > 0  # pushed outward (+y)


def test_beta_range_follows_current_or_nominal_spacing():
    field = _one_circle()
    q = np.array([[[2.0 + 2.0, 0.0], [10.0, 10.0]]])  # clearance 2.0
    p = np.zeros_like(q)
    big = _context(q, p, d_L=10.0)  # d = 6.18, d' = 3.7 > 2 → in range
    nominal = BetaSettings(spacing="nominal", nominal_spacing=np.array([2 * np.sin(np.pi / 10) * 5.0]))  # d' = 1.85 < 2
    assert BetaTerm(field, BetaSettings())(big)[0, 0, 0] > 0
    assert np.all(BetaTerm(field, nominal)(big)[0, 0] == 0.0)


def test_moving_obstacle_field_follows_its_path():
    path = Waypoints(np.array([0.0, 10.0]), np.array([[0.0, 0.0], [10.0, 0.0]]))
    field = ObstacleField((path,), np.array([1.0]), (), np.zeros((0, 2)))
    q = np.array([[[5.0, 3.0]]])
    assert field.clearance(q, 0.0)[0, 0, 0] == pytest.approx(np.hypot(5, 3) - 1)
    assert field.clearance(q, 5.0)[0, 0, 0] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "table, needle",
    [
        ({"circles": [{"center": [10.0, 0.0], "radius": -1.0}]}, "obstacles.circles.0.radius"),
        ({"circles": [{"center": [10.0, 0.0], "radius": 2.0}, {"center": [12.0, 0.0], "radius": 1.0}]}, "obstacles.circles[0] and obstacles.circles[1] overlap"),
        ({"circles": [{"center": [10.0, 0.0], "radius": 2.0}], "walls": [{"point": [11.0, 0.0], "normal": [-1.0, 0.0]}]}, "obstacles.circles[0] crosses obstacles.walls[0]"),
        ({"walls": [{"point": [0.0, 0.0], "normal": [0.0, 0.0]}]}, "non-zero"),
        ({"circles": [{"radius": 1.0}]}, "exactly one of center"),
        ({}, "at least one"),
        ({"circles": [{"center": [10.0, 0.0], "radius": 2.0}], "h_beta": 1.5}, "obstacles.h_beta"),
    ],
)
def test_bad_obstacle_tables_name_the_field(table, needle):
    data = scenario_data("obstacles-moving-leader")
    data["obstacles"] = table
    with pytest.raises(ConfigError) as err:
        parse_config(data)
    assert needle in str(err.value)


def test_overlap_is_accepted_when_allowed():
    cfg = ObstaclesConfig.model_validate({"circles": [{"center": [0, 0], "radius": 2.0}, {"center": [1, 0], "radius": 2.0}], "allow_overlap": True})
    assert len(cfg.circles) == 2


def test_agent_starting_inside_an_obstacle_is_rejected():
    with pytest.raises(ConfigError, match=r"obstacles\.circles\[0\]: agent \d+ of seed 0 starts inside"):
        run_scenario("obstacles-moving-leader", seeds=[0], overrides={"obstacles.circles": [{"center": [0.0, 0.0], "radius": 20.0}], "simulation.t_final": 1.0})


def test_scaling_without_obstacles_is_rejected():
    with pytest.raises(ConfigError, match="needs an \\[obstacles\\] table"):
        run_scenario("polygon-failures", seeds=[0], overrides={"scaling": {"enabled": True}, "simulation.t_final": 1.0})


def test_obstacle_dimension_must_match_agents():
    with pytest.raises(ConfigError, match="agents.dim"):
        run_scenario("obstacles-moving-leader", seeds=[0], overrides={"agents.dim": 3, "leader.origin": [0, 0, 0], "leader.velocity": [0.25, 0, 0], "simulation.t_final": 1.0})


def test_moving_leader_scenario_never_enters_an_obstacle():
    """Full run (300 s), three seeds: the ring passes over all four obstacles."""
    res = run_scenario("obstacles-moving-leader", seeds=[0, 1, 2])
    traj = res.trajectory
    assert traj.leader_q[-1, 0] > 50 + 5 + 1.5  # the leader has left the last obstacle behind
    for m in res.metrics:
        assert m["min_obstacle_clearance"] > 0, m["min_clearance_per_obstacle"]
        assert set(m["min_clearance_per_obstacle"]) == {"circles[0]", "circles[1]", "circles[2]", "circles[3]"}
        assert m["scaling_events"] == []
        assert len(m["formation_radius"]["time_s"]) == len(m["formation_radius"]["measured"])


def test_stationary_leader_scenario_never_enters_an_obstacle():
    """Three seeds, 40 s: every agent has passed the obstacle field without entering an obstacle."""
    res = run_scenario("obstacles-stationary-leader", seeds=[0, 1, 2], overrides={"simulation.t_final": 40.0})
    far_side = max(c.center[0] + c.radius for c in res.config.obstacles.circles)
    assert np.all(res.trajectory.q[-1, ..., 0] > far_side)
    for m in res.metrics:
        assert m["min_obstacle_clearance"] > 0, m["min_clearance_per_obstacle"]
        assert min(m["min_clearance_per_obstacle"].values()) < res.config.obstacles.d_prime_ratio * 3.0902  # the β term acted


def test_stationary_leader_at_the_paper_step_size_enters_obstacles_without_the_safety_filter():
    """dt = 0.1 (the paper's) and the β term alone: the step instability lets agents in; the safety filter keeps them out."""
    base = {"simulation.t_final": 40.0, "simulation.dt": 0.1}
    off = run_scenario("obstacles-stationary-leader", seeds=[0, 1], overrides={**base, "obstacles.safety": "off"})
    assert all(m["min_obstacle_clearance"] < 0 for m in off.metrics)
    on = run_scenario("obstacles-stationary-leader", seeds=[0, 1], overrides=base)
    assert all(m["min_obstacle_clearance"] > 0 for m in on.metrics)


def test_size_scaling_scenario_never_enters_an_obstacle():
    """Full run (230 s), three seeds: expand around the large obstacle, shrink through the gap."""
    res = run_scenario("size-scaling", seeds=[0, 1, 2])
    assert res.trajectory.leader_q[-1, 0] > 70 + 2 + 5  # past the side obstacles
    for m in res.metrics:
        assert m["min_obstacle_clearance"] > 0, m["min_clearance_per_obstacle"]
        kinds = [e["kind"] for e in m["scaling_events"]]
        assert kinds[0] == "expand" and "shrink" in kinds


def test_same_seed_same_numbers():
    a = run_scenario("obstacles-moving-leader", seeds=[4], overrides={"simulation.t_final": 30.0})
    b = run_scenario("obstacles-moving-leader", seeds=[4], overrides={"simulation.t_final": 30.0})
    assert np.array_equal(a.trajectory.q, b.trajectory.q)
    assert a.metrics[0]["min_obstacle_clearance"] == b.metrics[0]["min_obstacle_clearance"]


def test_beta_term_matches_eq4_built_from_the_potentials():
    """The β term for one agent equals c1β φ_β(‖q̂ − q‖_σ) n̂ + c2β b (p̂ − p) built from flockform.potentials."""
    from flockform.potentials import phi_beta, rho_h, sigma_gradient, sigma_norm, sigma_norm_scalar

    q, p = np.array([2.9, 0.6]), np.array([-0.3, 0.2])
    field = _one_circle(radius=2.0)
    ctx = _context(np.array([[q, [40.0, 40.0]]]), np.array([[p, [0.0, 0.0]]]))
    u = BetaTerm(field, BetaSettings())(ctx)[0, 0]
    a = q / np.linalg.norm(q)
    q_hat = 2.0 * a
    p_hat = (2.0 / np.linalg.norm(q)) * (p - (p @ a) * a)
    d_beta = sigma_norm_scalar(0.6 * 2 * np.sin(np.pi / 10) * 5.0, 0.1)
    z = sigma_norm(q_hat - q, 0.1)
    expected = 15.0 * phi_beta(z, d_beta, 0.9) * sigma_gradient(q_hat - q, 0.1) + 7.0 * rho_h(z / d_beta, 0.9) * (p_hat - p)
    assert np.linalg.norm(q) - 2.0 < 0.6 * 3.0902  # inside the β range, so the check is not trivially zero
    assert np.allclose(u, expected, rtol=1e-12, atol=1e-12)
