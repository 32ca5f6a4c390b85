"""The ``[model]`` table and each deviation of the authors' law against a hand-computed value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flockform.terms.beta import BetaSettings, BetaTerm
from flockform.scenario.config import ConfigError, parse_config
from flockform.terms.control import AlphaTerm, GammaTerm, SingleCircleAction, StepContext
from flockform.engine import simulate
from flockform.engine.fused import simulate_fused
from flockform.terms.alpha_numba import NumbaAlphaTerm
from flockform.terms.backends import default_terms
from flockform.supervisors.failures import FailureSchedule
from flockform.formation import Formation
from flockform.law import DEVIATIONS, LAWS, LawOptions, ModelConfig
from flockform.leader import Stationary, StationaryThenConstant
from flockform.obstacles import ObstacleField
from flockform.params import BatchParams, ControllerParams, Gains, ShapeParams
from flockform.state import State

AUTHORS = LAWS["authors"]


def _params(**shape) -> BatchParams:
    gains = Gains(c1_alpha=20.0, c2_alpha=6.0, c1_gamma=12.0, c2_gamma=9.0, c1_beta=40.0, c2_beta=10.0)
    base = dict(eps=0.3, eps_L=0.3, h=0.1, kappa=1.3, a=5.0, b=5.0, a_L=5.0, b_L=5.0, d_L=5.0)
    return BatchParams.from_params(ControllerParams(gains=gains, shape=ShapeParams(**(base | shape))))


def _ctx(q, p, params, formation, alive=None) -> StepContext:
    q = np.asarray(q, dtype=float)[None]
    p = np.asarray(p, dtype=float)[None]
    alive = np.ones(q.shape[:2], dtype=bool) if alive is None else alive
    return StepContext(q=q, p=p, sensed=alive, active=alive, t=0.0, q_r=np.zeros((1, 2)), p_r=np.zeros((1, 2)), params=params, formation=formation)


# ---- the [model] table -------------------------------------------------------------


def test_paper_law_is_all_paper_and_authors_switches_all_four():
    assert parse_config({"model": {"law": "paper"}}).model.options == LawOptions()
    assert all(getattr(LawOptions(), n) == "paper" for n in DEVIATIONS)
    opts = parse_config({"model": {"law": "authors"}}).model.options
    assert all(getattr(opts, n) == "authors" for n in DEVIATIONS)


@pytest.mark.parametrize("name", DEVIATIONS)
def test_each_deviation_is_settable_on_its_own(name):
    alone = ModelConfig(law="paper", **{name: "authors"}).options
    assert [getattr(alone, n) for n in DEVIATIONS] == ["authors" if n == name else "paper" for n in DEVIATIONS]
    back = ModelConfig(law="authors", **{name: "paper"}).options
    assert [getattr(back, n) for n in DEVIATIONS] == ["paper" if n == name else "authors" for n in DEVIATIONS]


def test_bad_model_values_name_the_field_and_the_choices():
    with pytest.raises(ConfigError, match=r"model\.law.*'paper', 'authors'.*'nope'"):
        parse_config({"model": {"law": "nope"}})
    with pytest.raises(ConfigError, match=r"model\.alpha_sigmoid"):
        parse_config({"model": {"alpha_sigmoid": "fast"}})
    with pytest.raises(ConfigError, match=r"model\.speed: unknown key"):
        parse_config({"model": {"speed": 1}})


def _not_from_the_paper() -> set[str]:
    """The built-in scenarios the README lists as "Not from the paper" (its own experiments)."""
    import re
    from pathlib import Path

    from flockform.scenario.builtin import scenario_names

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    paragraph = readme[readme.index("Not from the paper"):].split("\n\n", 1)[0]
    return set(re.findall(r"`([a-z0-9-]+)`", paragraph)) & set(scenario_names())


def test_paper_scenarios_keep_the_paper_law():
    from flockform.scenario.builtin import get_config, scenario_data, scenario_names

    own = _not_from_the_paper()
    assert {"formation-3d", "sinusoid-20", "obstacles-corridor"} <= own
    for name in scenario_names():
        if name in own:  # the project's own experiments name their law explicitly
            assert scenario_data(name)["model"]["law"] in LAWS, name
        elif not name.startswith("authors-"):
            assert get_config(name).model.options == LAWS["paper"], name


# ---- 1. α sigmoid argument ------------------------------------------------------------


def _alpha_by_hand(dist: float, d: float, width: float) -> float:
    """x-acceleration of agent 0 from agent 1 at (dist, 0), both at rest (eqs. 4–6), eps = 0.3, h = 0.1, κ = 1.3, a = b = 5, c1α = 20."""
    eps = 0.3
    s = math.sqrt(1 + eps * dist**2)
    z = (s - 1) / eps
    d_alpha = (math.sqrt(1 + eps * d**2) - 1) / eps
    r_alpha = (math.sqrt(1 + eps * (1.3 * d) ** 2) - 1) / eps
    x = z / r_alpha
    bump = 1.0 if x < 0.1 else 0.5 * (1 + math.cos(math.pi * (x - 0.1) / 0.9))
    w = (z - d_alpha) / width  # c = 0 for a = b
    phi = 5.0 * w / math.sqrt(1 + w * w)
    return 20.0 * bump * phi / s * dist


@pytest.mark.parametrize("dist", [1.2, 2.9, 3.6])  # repelled, attracted (flat bump), attracted (bump ramp)
def test_alpha_sigmoid_deviation_against_hand_value(dist):
    params = _params()
    formation = Formation(d_L=np.array([5.0]), n_agents=np.array([8]))
    d = float(formation.spacing[0])  # 2 sin(π/8)·5 = 3.8268 (eq. 8)
    assert d == pytest.approx(3.826834, abs=1e-6)
    ctx = _ctx([[0.0, 0.0], [dist, 0.0]], np.zeros((2, 2)), params, formation)
    for sigmoid, width in (("paper", 1.0), ("authors", d)):
        expected = _alpha_by_hand(dist, d, width)
        for term in (AlphaTerm(sigmoid=sigmoid), NumbaAlphaTerm(sigmoid=sigmoid)):
            u = term(ctx)[0]
            assert u[0, 0] == pytest.approx(expected, rel=1e-12)
            assert u[1, 0] == pytest.approx(-expected, rel=1e-12)
    assert abs(_alpha_by_hand(dist, d, d)) < abs(_alpha_by_hand(dist, d, 1.0))


# ---- 2. leader sigmoid ----------------------------------------------------------------------


@pytest.mark.parametrize("d_L", [2.5, 5.0, 10.0])
def test_leader_sigmoid_deviation_against_hand_value(d_L):
    params = _params(d_L=d_L, a_sigma_L=1.7)
    formation = Formation(d_L=np.array([d_L]), n_agents=np.array([8]))
    q = np.array([[d_L + 1.5, 0.0], [0.0, 0.5 * d_L]])  # outside and inside the ring
    ctx = _ctx(q, np.zeros((2, 2)), params, formation)
    eps = 0.3
    d_aL = (math.sqrt(1 + eps * d_L**2) - 1) / eps
    for sigmoid, slope in (("paper", 1.7 / d_aL), ("authors", 1.0 / d_L)):
        u = GammaTerm(SingleCircleAction(sigmoid=sigmoid))(ctx)[0]
        for i, dist in enumerate((d_L + 1.5, 0.5 * d_L)):
            s = math.sqrt(1 + eps * dist**2)
            w = slope * ((s - 1) / eps - d_aL)  # c_L = 0 for a_L = b_L
            expected = -12.0 * 5.0 * w / math.sqrt(1 + w * w) / s * dist
            assert u[i, i] == pytest.approx(expected, rel=1e-12)


def test_authors_leader_slope_follows_d_L_where_a_fixed_slope_does_not():
    """With a_σL fitted at d_L = 5 (ε_L = 0.3), the fixed Assumption 2 slope is 16 % low at d_L = 10, 38 % high at 2.5."""
    eps = 0.3

    def d_aL(x):
        return (math.sqrt(1 + eps * x * x) - 1) / eps

    a_sigma = d_aL(5.0) / 5.0
    assert a_sigma / d_aL(10.0) / (1 / 10.0) == pytest.approx(0.84, abs=0.005)
    assert a_sigma / d_aL(2.5) / (1 / 2.5) == pytest.approx(1.38, abs=0.005)


# ---- 3. β velocity ------------------------------------------------------------------------------


def test_beta_velocity_deviation_against_hand_value():
    """Agent at (0, 7) moving (1, −0.5) by a circle of radius 5 at the origin; d′ = 3, h_β = 0.9."""
    params = _params()
    formation = Formation(d_L=np.array([5.0]), n_agents=np.array([8]))
    d = float(formation.spacing[0])
    settings = BetaSettings(d_prime_ratio=3.0 / d, spacing="nominal", nominal_spacing=np.array([d]))
    field = ObstacleField((Stationary(np.zeros(2)),), np.array([5.0]), (), np.zeros((0, 2)))
    p = np.array([[1.0, -0.5], [0.0, 0.0]])
    ctx = _ctx([[0.0, 7.0], [40.0, 40.0]], p, params, formation)
    eps = 0.3
    s = math.sqrt(1 + eps * 4.0)  # q̂ = (0, 5), q̂ − q = (0, −2)
    z = (s - 1) / eps
    d_beta = (math.sqrt(1 + eps * 9.0) - 1) / eps
    x = z / d_beta
    b = 0.5 * (1 + math.cos(math.pi * (x - 0.9) / 0.1)) if x >= 0.9 else 1.0
    w = z - d_beta
    grad_y = 40.0 * b * (w / math.sqrt(1 + w * w) - 1.0) / s * (-2.0)
    p_hat = np.array([5.0 / 7.0 * 1.0, 0.0])  # μ P p with μ = 5/7, P = I − e_y e_yᵀ
    for velocity, expected in (
        ("paper", np.array([0.0, grad_y]) + 10.0 * b * (p_hat - p[0])),
        ("authors", np.array([0.0, grad_y]) - 10.0 * b * p[0]),
    ):
        u = BetaTerm(field, settings, velocity=velocity)(ctx)[0, 0]
        np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-12)
    assert b > 0.5


# ---- 4. failure timing --------------------------------------------------------------------------


def test_failure_timing_deviation_against_hand_value():
    """Agent 1 fails at t = 0.1: the authors' timing moves it once more and agent 0 sees its old velocity once."""
    params = _params()
    q0 = np.array([[[0.0, 0.0], [2.0, 0.0], [-6.0, 0.0], [0.0, 6.0]]])
    p0 = np.array([[[0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]])
    start = State(q=q0, p=p0, alive=np.ones((1, 4), dtype=bool))
    runs = {}
    for timing in ("paper", "authors"):
        fs = FailureSchedule(np.array([[np.inf, 0.1, np.inf, np.inf]]), mode="frozen", timing=timing)
        runs[timing] = simulate(start, params, Stationary(), t_final=0.3, dt=0.1, failures=fs)
    paper, authors = runs["paper"], runs["authors"]
    # identical up to the failure step (frame 1, t = 0.1), where the paper has already zeroed p_1
    np.testing.assert_array_equal(paper.q[:2], authors.q[:2])
    np.testing.assert_array_equal(paper.p[:1], authors.p[:1])
    np.testing.assert_array_equal(paper.p[1, 0, [0, 2, 3]], authors.p[1, 0, [0, 2, 3]])
    assert np.all(paper.p[1, 0, 1] == 0)
    q1, p1 = authors.q[1, 0, 1], authors.p[1, 0, 1]
    assert np.linalg.norm(p1) > 0.5
    # paper: zeroed before the step, so it stays put; authors: one more explicit Euler move
    np.testing.assert_array_equal(paper.q[2, 0, 1], q1)
    np.testing.assert_allclose(authors.q[2, 0, 1], q1 + 0.1 * p1, rtol=0, atol=1e-15)
    assert np.all(paper.p[2:, 0, 1] == 0) and np.all(authors.p[2:, 0, 1] == 0)
    # agent 0's velocity differs by dt·c2α·a_01·(p_1 − 0): the consensus term saw p_1 once
    dist = np.linalg.norm(authors.q[1, 0, 1] - authors.q[1, 0, 0])
    eps, d = 0.3, float(authors.spacing[1, 0])
    z = (math.sqrt(1 + eps * dist**2) - 1) / eps
    x = z / ((math.sqrt(1 + eps * (1.3 * d) ** 2) - 1) / eps)
    a01 = 1.0 if x < 0.1 else 0.5 * (1 + math.cos(math.pi * (x - 0.1) / 0.9))
    np.testing.assert_allclose(authors.p[2, 0, 0] - paper.p[2, 0, 0], 0.1 * 6.0 * a01 * p1, rtol=1e-9, atol=1e-13)
    # N of eq. 8 drops in the failure step under both timings
    assert paper.n_agents[1, 0] == authors.n_agents[1, 0] == 3


def test_failure_timing_is_validated():
    with pytest.raises(ValueError, match="timing"):
        FailureSchedule(np.full((1, 3), np.inf), timing="late")


# ---- fast paths under the authors' law ------------------------------------------------------------


def test_fused_equals_reference_under_the_authors_law():
    B, N = 3, 8
    params = BatchParams.from_params([ControllerParams(shape=ShapeParams(eps=e, eps_L=e, d_L=dl)) for e, dl in ((0.3, 5.0), (0.1, 3.0), (0.5, 7.0))])
    state = State.random_normal(B, N, 2, std=5.0, seed=4)
    leader = StationaryThenConstant(np.zeros(2), np.array([0.3, 0.1]), t0=1.0)
    for law in (AUTHORS, LawOptions(alpha_sigmoid="authors"), LawOptions(leader_sigmoid="authors")):
        kw = dict(t_final=3.0, dt=0.1, integrator="euler", record_every=5)
        ref = simulate(state, params, leader, terms=default_terms("dense", law), **kw)
        got = simulate_fused(state, params, leader, law=law, **kw)
        other = simulate(state, params, leader, **kw)
        assert np.abs(ref.q[-1] - other.q[-1]).max() > 1e-3  # the law changes the run
        np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=1e-10)


def test_numba_engine_equals_dense_under_the_authors_law_with_failures():
    B, N = 2, 8
    params = _params()
    params = BatchParams(**{k: np.repeat(v, B) for k, v in vars(params).items()})
    state = State.random_normal(B, N, 2, std=4.0, seed=9)
    fail_time = np.full((B, N), np.inf)
    fail_time[:, 3] = 0.5
    failures = FailureSchedule(fail_time, mode="frozen", timing="authors")
    kw = dict(t_final=2.0, failures=failures)
    ref = simulate(state, params, Stationary(), terms=default_terms("dense", AUTHORS), **kw)
    got = simulate(state, params, Stationary(), terms=default_terms("numba", AUTHORS), **kw)
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=1e-10)
