"""The robust law (model.law = "robust"): its bundle, the split leader damping, fast paths, the formed study."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from flockform.cli import main
from flockform.scenario.config import ConfigError, parse_config
from flockform.terms.control import GammaTerm, StepContext
from flockform.engine import simulate
from flockform.terms.backends import default_terms
from flockform.engine.fused import simulate_fused
from flockform.formation import Formation
from flockform.formed_study import CaseResult, case_config, failures_config, run_case, wilson_interval
from flockform.law import LAWS, LawOptions
from flockform.leader import Stationary, StationaryThenConstant
from flockform.metrics.formation import pairwise_distances, relative_speed_max, settled_mask, time_to_settle
from flockform.params import BatchParams, ControllerParams, ShapeParams
from flockform.robust import robust_c1_alpha
from flockform.state import State

ROBUST = LAWS["robust"]


def test_c1_alpha_rule_by_hand():
    # N = 8, d_L = 5: d = 2·5·sin(22.5°) = 3.826834; 1 + 0.1 d² = 2.464466
    d = 3.826834323650898
    assert robust_c1_alpha(8, 5.0, 0.1, 5.0, 10.0) == pytest.approx(30 * 2.464466094067262 / (7.5 * d), rel=1e-12)
    # N = 31: d = 10 sin(π/31) = 1.012899...
    d31 = 10 * math.sin(math.pi / 31)
    assert robust_c1_alpha(31, 5.0, 0.1, 5.0, 10.0) == pytest.approx(30 * (1 + 0.1 * d31**2) / (7.5 * d31), rel=1e-12)


def test_a_file_without_a_law_gets_the_robust_bundle_and_keeps_its_own_keys():
    cfg = parse_config({"agents": {"n": 8}})
    assert cfg.model.law == "robust" and cfg.model.options == ROBUST
    assert (cfg.gains.c2_alpha, cfg.gains.c1_gamma, cfg.gains.c2_gamma, cfg.shape.b, cfg.shape.b_L) == (4.0, 6.0, 3.0, 10.0, 10.0)
    assert cfg.gains.c1_alpha == pytest.approx(robust_c1_alpha(8, 5.0, 0.1, 5.0, 10.0))
    assert ROBUST == LawOptions(alpha_sigmoid="authors", c2_gamma_tangential=0.5, alpha_unit_repulsion=True, leader_feedforward=True, euler_lookahead=True)
    own = parse_config({"agents": {"n": 12}, "gains": {"c2_gamma": 8.0, "c1_alpha": 7.0}, "shape": {"d_L": 4.0}})
    assert (own.gains.c2_gamma, own.gains.c1_alpha, own.gains.c1_gamma) == (8.0, 7.0, 6.0)
    big = parse_config({"agents": {"n": 40}})
    assert big.model.options.c2_gamma_tangential == pytest.approx(10 / 40)  # min(0.5, 10/N)
    assert parse_config({"agents": {"n": 40}, "model": {"c2_gamma_tangential": 0.7}}).model.options.c2_gamma_tangential == 0.7
    rule = parse_config({"agents": {"n": 12}, "shape": {"d_L": 4.0}})
    assert rule.gains.c1_alpha == pytest.approx(robust_c1_alpha(12, 4.0, 0.1, 5.0, 10.0))
    paper = parse_config({"model": {"law": "paper"}})
    assert paper.gains.model_dump() == {"c1_alpha": 8.1, "c2_alpha": 2.3, "c1_beta": 15.0, "c2_beta": 7.0, "c1_gamma": 6.5, "c2_gamma": 8.0}
    assert paper.shape.b_L == 3.0 and paper.model.options == LawOptions()


def test_robust_bad_values_are_named():
    with pytest.raises(ConfigError, match="c2_gamma_tangential"):
        parse_config({"model": {"c2_gamma_tangential": 0.0}})
    with pytest.raises(ConfigError, match="agents.n"):
        parse_config({"agents": {"n": 2}})


def _ctx(q, p, q_r, p_r, params):
    B, N, _ = q.shape
    alive = np.ones((B, N), bool)
    return StepContext(q=q, p=p, sensed=alive, active=alive, t=0.0, q_r=q_r, p_r=p_r, params=params,
                       formation=Formation(d_L=params.d_L.copy(), n_agents=np.full(B, max(N, 2))))


def test_split_leader_damping_by_hand():
    params = BatchParams.from_params(ControllerParams())
    # one agent exactly on the ring (φ_αL = 0, no gradient part), velocity (1, 2) relative to the leader
    q = np.array([[[5.0, 0.0]]])
    p = np.array([[[1.5, 2.0]]])
    q_r, p_r = np.zeros((1, 2)), np.array([[0.5, 0.0]])
    u = GammaTerm(tangential=0.5)(_ctx(q, p, q_r, p_r, params))
    # radial part (1, 0) damped by c2γ = 8, tangential (0, 2) by 0.5; δ² = 1e-6 against ‖rel‖² = 25
    w = 25.0 / (25.0 + 1e-6)
    np.testing.assert_allclose(u[0, 0], [-8.0 * w - 0.5 * (1 - w), -0.5 * 2.0], rtol=0, atol=1e-12)
    iso = GammaTerm()(_ctx(q, p, q_r, p_r, params))
    np.testing.assert_allclose(iso[0, 0], [-8.0, -16.0], rtol=0, atol=1e-12)


def test_fused_and_numba_equal_reference_under_the_robust_law():
    B, N = 3, 8
    params = BatchParams.from_params([ControllerParams(shape=ShapeParams(b=10.0, b_L=10.0, d_L=dl)) for dl in (5.0, 3.0, 7.0)])
    state = State.random_normal(B, N, 2, std=5.0, seed=4)
    leader = StationaryThenConstant(np.zeros(2), np.array([0.3, 0.1]), t0=1.0)
    for integrator in ("euler", "semi-implicit"):
        kw = dict(t_final=3.0, dt=0.1, integrator=integrator, record_every=1)
        ref = simulate(state, params, leader, terms=default_terms("dense", ROBUST), leader_feedforward=True, euler_lookahead=True, **kw)
        parts = [{"c2_gamma_tangential": None}, {"alpha_unit_repulsion": False}, {"leader_feedforward": False}]
        if integrator == "euler":
            parts.append({"euler_lookahead": False})
        for part in parts:
            less = replace(ROBUST, **part)
            other = simulate(
                state, params, leader, terms=default_terms("dense", less), leader_feedforward=less.leader_feedforward, euler_lookahead=less.euler_lookahead, **kw
            )
            assert np.abs(ref.q[-1] - other.q[-1]).max() > 1e-3, part  # each robust option changes the run
        num = simulate(state, params, leader, terms=default_terms("numba", ROBUST), leader_feedforward=True, euler_lookahead=True, **kw)
        closest = np.empty(B)
        got = simulate_fused(state, params, leader, law=ROBUST, closest_pair_after=1.0, closest_pair_out=closest, **kw)
        closest_cells = np.empty(B)
        cells = simulate_fused(state, params, leader, law=ROBUST, pair_search="cells", closest_pair_after=1.0, closest_pair_out=closest_cells, **kw)
        for run in (num, got, cells):
            np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=1e-10)
            np.testing.assert_allclose(run.p, ref.p, rtol=0, atol=1e-10)
        # the closest pair from t = 1 s on, from the reference's frames (every step is recorded)
        late = ref.t >= 1.0 - 1e-9
        expect = pairwise_distances(ref.q[late]).min(axis=(0, 2, 3))
        np.testing.assert_allclose(closest, expect, rtol=1e-12)
        # the cell list's closest pair is the all-pairs one on the same states (the two runs differ by round-off)
        late_cells = pairwise_distances(cells.q[late]).min(axis=(0, 2, 3))
        np.testing.assert_allclose(closest_cells, late_cells, rtol=1e-12)


def _ring_with_holes(B: int, n: int, d_L: float, seed: int) -> State:
    """``n`` of ``n + 12`` polygon places (12 empty, in holes), radius within 1 % of d_L, small velocities."""
    rng = np.random.default_rng(seed)
    q = np.empty((B, n, 2))
    for b in range(B):
        places = np.sort(rng.choice(n + 12, n, replace=False))
        ang = 2 * np.pi * places / (n + 12) + rng.normal(0.0, 0.002, n)
        rad = d_L * (1.0 + rng.uniform(-0.01, 0.01, n))
        q[b] = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)
    return State(q=q, p=rng.normal(0.0, 0.02, (B, n, 2)), alive=np.ones((B, n), bool))


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
def test_fused_loops_equal_reference_with_hole_filling(integrator):
    B, N = 2, 200
    params = BatchParams.from_params([ControllerParams(shape=ShapeParams(b=10.0, b_L=10.0, d_L=dl)) for dl in (5.0, 6.0)])
    state = _ring_with_holes(B, N, 5.0, seed=7)
    state = State(q=state.q * np.array([1.0, 1.2])[:, None, None], p=state.p, alive=state.alive)
    leader = StationaryThenConstant(np.zeros(2), np.array([0.2, 0.1]), t0=1.0)
    law = replace(ROBUST, hole_filling=0.05)
    kw = dict(t_final=3.0, dt=0.1, integrator=integrator, record_every=1)
    ref = simulate(state, params, leader, terms=default_terms("dense", law), leader_feedforward=True, euler_lookahead=True, **kw)
    off = simulate(state, params, leader, terms=default_terms("dense", ROBUST), leader_feedforward=True, euler_lookahead=True, **kw)
    assert np.abs(ref.q[-1] - off.q[-1]).max() > 1e-3  # the rule acts
    for search in ("all", "cells"):
        got = simulate_fused(state, params, leader, law=law, pair_search=search, **kw)
        np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=1e-10)
    num = simulate(state, params, leader, terms=default_terms("numba", law, n_agents=N), leader_feedforward=True, euler_lookahead=True, **kw)
    np.testing.assert_allclose(num.q, ref.q, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="hole_filling needs 2-D"):
        simulate_fused(State.random_normal(1, 5, 3, seed=0), BatchParams.from_params(ControllerParams()), Stationary(np.zeros(3)), t_final=1.0, law=law)


def test_hole_filling_rule_of_n():
    from flockform.robust import HOLE_FILLING_GAIN, HOLE_FILLING_MIN_N, robust_hole_filling

    assert (HOLE_FILLING_GAIN, HOLE_FILLING_MIN_N) == (0.005, 200)
    assert [robust_hole_filling(n) for n in (3, 31, 100, 199, 200, 1000)] == [0.0] * 4 + [0.005] * 2
    assert robust_hole_filling(1000, dim=3) == 0.0
    assert parse_config({"agents": {"n": 1000}}).model.options.hole_filling == 0.005
    assert parse_config({"agents": {"n": 100}}).model.options.hole_filling == 0.0
    assert parse_config({"agents": {"n": 1000, "dim": 3}}).model.options.hole_filling == 0.0
    assert parse_config({"agents": {"n": 1000}, "model": {"hole_filling": 0.0}}).model.options.hole_filling == 0.0
    assert parse_config({"agents": {"n": 20}, "model": {"hole_filling": 0.01}}).model.options.hole_filling == 0.01
    assert parse_config({"agents": {"n": 1000}, "model": {"law": "paper"}}).model.options.hole_filling == 0.0


def test_large_ring_values_rule_of_n():
    from flockform.robust import LARGE_RING_MIN_N, ROBUST_VALUES, robust_values

    assert LARGE_RING_MIN_N == 200
    assert robust_values(199) == ROBUST_VALUES
    assert robust_values(200)["gains"] == {**ROBUST_VALUES["gains"], "c2_alpha": 2.5}
    assert robust_values(200)["shape"] == {**ROBUST_VALUES["shape"], "b_L": 30.0}
    robust_values(1000)["gains"]["c2_alpha"] = 0.0  # a fresh copy each call
    assert robust_values(1000)["gains"]["c2_alpha"] == 2.5
    for n, c2_alpha, b_L in ((8, 4.0, 10.0), (199, 4.0, 10.0), (200, 2.5, 30.0), (1000, 2.5, 30.0)):
        cfg = parse_config({"agents": {"n": n}})
        assert (cfg.gains.c2_alpha, cfg.shape.b_L) == (c2_alpha, b_L)
    cfg = parse_config({"agents": {"n": 1000}, "gains": {"c2_alpha": 4.0}, "shape": {"b_L": 10.0}})
    assert (cfg.gains.c2_alpha, cfg.shape.b_L) == (4.0, 10.0)  # the file's values win
    paper = parse_config({"agents": {"n": 1000}, "model": {"law": "paper"}})
    assert (paper.gains.c2_alpha, paper.shape.b_L) == (2.3, 3.0)


def test_hole_filling_bad_values_are_named():
    from flockform.scenario.builtin import get_config

    with pytest.raises(ConfigError, match=r"model.hole_filling.*0 <= value <= 10"):
        parse_config({"model": {"hole_filling": -1.0}})
    with pytest.raises(ConfigError, match=r"model.hole_filling must be 0 with agents.dim = 3"):
        parse_config({"agents": {"n": 300, "dim": 3}, "model": {"hole_filling": 0.005}})
    with pytest.raises(ConfigError, match=r"model.hole_filling must be 0 with agents.dim = 2 and a \[rings\] table"):
        get_config("multi-circle-triangle", {"model.hole_filling": 0.005})


def test_closest_pair_arguments_go_together():
    params = BatchParams.from_params(ControllerParams())
    state = State.random_normal(1, 4, 2, std=5.0, seed=1)
    with pytest.raises(ValueError, match="closest_pair"):
        simulate_fused(state, params, StationaryThenConstant(np.zeros(2), np.zeros(2), 0.0), t_final=1.0, closest_pair_after=0.0)


@pytest.mark.parametrize(("k", "n"), [(0, 10), (5, 10), (10, 10), (999, 1000), (1, 3)])
def test_wilson_interval_equals_scipy(k, n):
    from scipy.stats import binomtest

    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ref.low, ref.high), abs=1e-9)


def test_study_case_equals_a_plain_engine_run():
    cfg = case_config("robust", 5, "euler", 0.5, t_final=12.0, record_every=5)
    tts, closest, nan = run_case(cfg, [3, 4])
    from flockform.scenario.runner import run_scenario

    res = run_scenario(cfg, seeds=[3, 4])
    expect = [m["time_to_settle_s"] for m in res.metrics]
    assert [None if np.isnan(v) else v for v in tts] == expect
    assert not nan.any() and np.all(closest > 0)
    r = CaseResult.from_runs(dict(mode="robust", n=5, integrator="euler", leader_speed=0.5, t_final=12.0), tts, closest, nan)
    assert r.seeds == 2 and r.settled == sum(v is not None for v in expect)


@pytest.mark.parametrize("n", [6, 200])
def test_study_case_outcomes_do_not_depend_on_chunks_or_jobs(monkeypatch, n):
    from flockform import formed_study

    cfg = case_config("robust", n, "semi-implicit", 0.0, t_final=7.0, record_every=5)
    seeds = [0, 1, 2, 3, 4]
    whole = run_case(cfg, seeds)
    monkeypatch.setattr(formed_study, "_chunks", lambda s, *_: [s[i : i + 2] for i in range(0, len(s), 2)])
    for jobs in (1, 2):
        ticks = []
        got = run_case(cfg, seeds, jobs=jobs, progress=ticks.append)
        assert ticks == [2, 2, 1]
        for a, b in zip(got, whole):
            np.testing.assert_array_equal(a, b)


def test_study_formed_cli_writes_table_plot_and_meta(tmp_path, capsys):
    out = tmp_path / "st"
    rc = main(["study", "formed", "--n", "4,6", "--seeds", "0:3", "--mode", "paper,robust", "--integrator", "euler", "--t-final", "8", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader((out / "formed.csv").open()))
    assert [(r["mode"], r["n"]) for r in rows] == [("paper", "4"), ("paper", "6"), ("robust", "4"), ("robust", "6")]
    assert all(r["seeds"] == "3" for r in rows)
    assert (out / "formed.png").read_bytes()[:4] == b"\x89PNG"
    assert "| robust | 6 | euler |" in (out / "formed.md").read_text()
    meta = json.loads((out / "study.json").read_text())
    assert meta["seeds"] == [0, 3] and meta["modes"] == ["paper", "robust"] and meta["version"]


def test_study_formed_failures_run_per_integrator(tmp_path):
    out = tmp_path / "fail"
    rc = main(["study", "formed", "--n", "4", "--seeds", "0:2", "--mode", "robust", "--integrator", "euler,semi-implicit",
               "--t-final", "6", "--failures", "--out", str(out)])
    assert rc == 0
    meta = json.loads((out / "study.json").read_text())
    assert [(f["mode"], f["integrator"], f["seeds"]) for f in meta["failures"]] == [("robust", "euler", 2), ("robust", "semi-implicit", 2)]
    md = (out / "formed.md").read_text()
    assert "| robust | euler | " in md and "| robust | semi-implicit | " in md
    assert failures_config("robust", integrator="euler").simulation.integrator == "euler"


@pytest.mark.parametrize(
    ("args", "msg"),
    [(["--n", "2"], "--n"), (["--seeds", "5:x"], "--seeds"), (["--mode", "fast"], "--mode"), (["--integrator", "rk4"], "--integrator"), (["--t-final", "1"], "--t-final"),
     (["--jobs", "0"], "--jobs")],
)
def test_study_formed_bad_input_exits_2_naming_the_option(tmp_path, capsys, args, msg):
    rc = main(["study", "formed", "--out", str(tmp_path / "x"), *args])
    assert rc == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err


def test_unit_repulsion_by_hand():
    # two agents 0.5 m apart, d = 2 (two agents: eq. 8 with N = 2 gives d = 2 d_L, so d_L = 1), ε = 0.1, a = 5, b = 10
    params = BatchParams.from_params(ControllerParams(shape=ShapeParams(b=10.0, d_L=1.0)))
    q = np.array([[[0.0, 0.0], [0.5, 0.0]]])
    p = np.zeros_like(q)
    ctx = _ctx(q, p, np.zeros((1, 2)), np.zeros((1, 2)), params)
    eps, d, s = 0.1, 2.0, 0.5
    z = (math.sqrt(1 + eps * s * s) - 1) / eps
    d_alpha = (math.sqrt(1 + eps * d * d) - 1) / eps
    c = 5.0 / math.sqrt(4 * 5.0 * 10.0)
    w = (z - d_alpha) / d + c  # authors' argument
    phi = 0.5 * (15.0 * w / math.sqrt(1 + w * w) - 5.0)
    g = d / math.sqrt(1 + eps * d * d)
    from flockform.terms.control import AlphaTerm

    u = AlphaTerm(sigmoid="authors", unit_repulsion=True)(ctx)
    assert phi < 0 and z / ((math.sqrt(1 + eps * (1.2 * d) ** 2) - 1) / eps) < 0.2  # repulsive, inside the bump's flat part
    np.testing.assert_allclose(u[0, 0], [-8.1 * abs(phi) * g, 0.0], rtol=1e-12)
    np.testing.assert_allclose(u[0, 1], [8.1 * abs(phi) * g, 0.0], rtol=1e-12)
    plain = AlphaTerm(sigmoid="authors")(ctx)
    np.testing.assert_allclose(plain[0, 0], [-8.1 * abs(phi) * s / math.sqrt(1 + eps * s * s), 0.0], rtol=1e-12)


def test_leader_feedforward_carries_a_formed_pair():
    # two agents on opposite sides of a ring of radius 1 (d = 2 = their distance): no force acts
    params = BatchParams.from_params(ControllerParams(shape=ShapeParams(d_L=1.0)))
    state = State.at_rest(np.array([[[1.0, 0.0], [-1.0, 0.0]]]))
    v = np.array([2.0, 0.5])
    leader = StationaryThenConstant(np.zeros(2), v, t0=1.0)
    kw = dict(t_final=6.0, dt=0.1, record_every=1)
    runs = {}
    for integrator in ("euler", "semi-implicit"):
        for ff in (True, False):
            tr = simulate(state, params, leader, terms=default_terms("dense", ROBUST), leader_feedforward=ff, integrator=integrator, **kw)
            runs[integrator, ff] = np.abs(tr.q - tr.leader_q[:, None, None, :] - state.q).max(axis=(1, 2, 3))
    # both schemes: exact, each agent moves by the leader's displacement at every step
    assert runs["euler", True].max() < 1e-12
    assert runs["semi-implicit", True].max() < 1e-12
    # without it the pair lags the leader
    assert runs["euler", False].max() > 0.05 and runs["semi-implicit", False].max() > 0.05


@pytest.mark.parametrize("kernel", ["reference", "fused"])
@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
def test_a_carried_pair_is_at_rest_relative_to_the_leader_at_every_frame(integrator, kernel):
    # the pair of the test above, carried by the feedforward through the leader's start at t0 = 1 s:
    # its velocity state equals the leader velocity that matches it (leader_p_tracked) at every frame
    params = BatchParams.from_params(ControllerParams(shape=ShapeParams(d_L=1.0)))
    state = State.at_rest(np.array([[[1.0, 0.0], [-1.0, 0.0]]]))
    v = np.array([2.0, 0.5])
    leader = StationaryThenConstant(np.zeros(2), v, t0=1.0)
    run = simulate if kernel == "reference" else simulate_fused
    extra = {"terms": default_terms("dense", ROBUST), "leader_feedforward": True} if kernel == "reference" else {"law": ROBUST}
    tr = run(state, params, leader, t_final=6.0, dt=0.1, integrator=integrator, record_every=1, **extra)
    assert relative_speed_max(tr).max() < 1e-9
    # against the leader's own p_r(t) the semi-implicit state lags by the whole step at the frame t0
    own = np.linalg.norm(tr.p - tr.leader_p[:, None, None, :], axis=-1).max(axis=(1, 2))
    at_start = np.isclose(tr.t, 1.0)
    if integrator == "semi-implicit":
        assert own[at_start] == pytest.approx([np.linalg.norm(v)]) and own[~at_start].max() < 1e-9
        assert settled_mask(tr).any() and time_to_settle(tr)[0] == pytest.approx(0.0)
    else:
        assert own.max() < 1e-9


def test_leader_velocity_of_state_by_hand():
    # leader at rest until 1 s, then 2 m/s along x: euler reads p_r(t); semi-implicit the last step's displacement / dt
    from flockform.engine.checks import leader_velocity_of_state

    lead = StationaryThenConstant(np.zeros(2), np.array([2.0, 0.0]), t0=1.0)
    for t, euler, semi in ((0.0, 0.0, 0.0), (1.0, 2.0, 0.0), (1.05, 2.0, 1.0), (1.1, 2.0, 2.0), (3.0, 2.0, 2.0)):
        assert leader_velocity_of_state(lead, t, 0.1, "euler") == pytest.approx([euler, 0.0])
        assert leader_velocity_of_state(lead, t, 0.1, "semi-implicit") == pytest.approx([semi, 0.0], abs=1e-9)


def test_leader_feedforward_reads_by_hand():
    # leader at rest until 1 s, then 2 m/s along x; q_r(t) = 2 max(t − 1, 0) e_x
    from flockform.engine.checks import leader_feedforward

    lead = StationaryThenConstant(np.zeros(2), np.array([2.0, 0.0]), t0=1.0)
    dt = 0.1
    # euler: p_r(t), p_r(t + dt) − p_r(t)
    for t, read, inc in ((0.95, 0.0, 2.0), (1.0, 2.0, 0.0), (0.5, 0.0, 0.0)):
        r, i = leader_feedforward(lead, t, dt, "euler")
        assert r == pytest.approx([read, 0.0]) and i == pytest.approx([inc, 0.0])
    # semi-implicit: the displacement rate over the last step, and its change over the next
    # t = 1.0: last step [0.9, 1.0] moved 0, next [1.0, 1.1] moves 0.2 m -> read 0, increment 2
    # t = 1.05: last [0.95, 1.05] moved 0.1 m -> 1 m/s; next [1.05, 1.15] 0.2 m -> 2 m/s
    for t, read, inc in ((1.0, 0.0, 2.0), (1.05, 1.0, 1.0), (1.1, 2.0, 0.0), (0.0, 0.0, 0.0)):
        r, i = leader_feedforward(lead, t, dt, "semi-implicit")
        assert r == pytest.approx([read, 0.0], abs=1e-9) and i == pytest.approx([inc, 0.0], abs=1e-9)


@pytest.mark.parametrize("kernel", ["reference", "fused-all", "fused-cells"])
def test_euler_lookahead_is_semi_implicit_one_step_later(kernel):
    # Under explicit Euler q_{k+1} = q_k + dt p_k is known before the step, so with u read at
    # (q_{k+1}, p_k) the pair (Q_k, p_k) = (q_{k+1}, p_k) follows p' = p + dt u(Q, p), Q' = Q + dt p':
    # the semi-implicit scheme started at Q_0 = q_0 + dt p_0, with the leader read one step later.
    dt, v = 0.1, np.array([0.4, -0.2])
    B, N = 2, 7
    params = BatchParams.from_params([ControllerParams(shape=ShapeParams(b=10.0, b_L=10.0, d_L=dl)) for dl in (5.0, 3.0)])
    start = State.random_normal(B, N, 2, std=5.0, seed=11)
    p0 = np.random.default_rng(12).normal(size=start.q.shape)
    euler_leader = StationaryThenConstant(np.array([1.0, 2.0]), v, t0=0.0)
    semi_leader = StationaryThenConstant(np.array([1.0, 2.0]) + dt * v, v, t0=0.0)
    plain = replace(ROBUST, leader_feedforward=False)
    kw = dict(t_final=4.0, dt=dt, record_every=1)
    la_state = State.unchecked(start.q, p0, start.alive, 0.0)
    semi_state = State.unchecked(start.q + dt * p0, p0, start.alive, 0.0)
    semi = simulate(semi_state, params, semi_leader, terms=default_terms("dense", plain), integrator="semi-implicit", **kw)
    if kernel == "reference":
        la = simulate(la_state, params, euler_leader, terms=default_terms("dense", plain), integrator="euler", euler_lookahead=True, **kw)
    else:
        la = simulate_fused(la_state, params, euler_leader, law=plain, integrator="euler", pair_search=kernel.split("-")[1], **kw)
    np.testing.assert_allclose(la.q[1:], semi.q[:-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(la.p, semi.p, rtol=0, atol=1e-9)
    # without the look-ahead explicit Euler is another scheme
    off = simulate(la_state, params, euler_leader, terms=default_terms("dense", plain), integrator="euler", **kw)
    assert np.abs(off.q[1:] - semi.q[:-1]).max() > 1e-2


def test_euler_lookahead_by_hand_and_only_under_euler():
    # agent 0 moving towards a leader ring of radius 1, only the γ term acting (agent 1 is a
    # bystander): the γ term is read at q + dt p under explicit Euler (hand-computed force)
    c = ControllerParams(shape=ShapeParams(d_L=1.0))
    params = BatchParams.from_params(c)
    q0, p0, dt = np.array([[[2.0, 0.0], [0.0, -9.0]]]), np.array([[[-3.0, 0.0], [0.0, 0.0]]]), 0.1
    state = State.unchecked(q0, p0, np.ones((1, 2), dtype=bool), 0.0)
    lead = StationaryThenConstant(np.zeros(2), np.zeros(2), t0=0.0)
    gamma = GammaTerm()
    for integ, look in (("euler", True), ("semi-implicit", False)):
        got = simulate(state, params, lead, terms=[gamma], integrator=integ, euler_lookahead=True, t_final=dt, dt=dt)
        x = q0[0, 0, 0] + (dt * p0[0, 0, 0] if look else 0.0)  # where the γ term reads the agent
        # eq. 4-5 γ term on the x axis: −c1γ φ_αL(‖x‖_σ) x / sqrt(1 + ε_L x²) − c2γ p
        s = c.shape
        z = (math.sqrt(1 + s.eps_L * x * x) - 1) / s.eps_L
        dal = (math.sqrt(1 + s.eps_L * s.d_L**2) - 1) / s.eps_L
        cl = abs(s.a_L - s.b_L) / math.sqrt(4 * s.a_L * s.b_L)
        arg = s.a_sigma_L * (z - dal) / dal + cl
        phi = 0.5 * ((s.a_L + s.b_L) * arg / math.sqrt(1 + arg * arg) + (s.a_L - s.b_L))
        u = -c.gains.c1_gamma * phi * x / math.sqrt(1 + s.eps_L * x * x) - c.gains.c2_gamma * p0[0, 0, 0]
        assert got.p[-1, 0, 0, 0] == pytest.approx(p0[0, 0, 0] + dt * u, abs=1e-12)


def test_euler_lookahead_switch_and_its_step_limit():
    from flockform.engine.stability import euler_dt_limit, leader_dt_limit, leader_mode

    base = {"agents": {"n": 8}, "simulation": {"integrator": "euler", "dt": 0.1, "t_final": 1.0}}
    robust = parse_config({**base, "model": {"law": "robust"}})
    off = parse_config({**base, "model": {"law": "robust", "euler_lookahead": False}})
    paper = parse_config({**base, "model": {"law": "paper"}})
    assert robust.model.options.euler_lookahead and not off.model.options.euler_lookahead
    assert not paper.model.options.euler_lookahead and not LAWS["authors"].euler_lookahead
    g, sh = robust.gains, robust.shape
    c, k = leader_mode(g.c1_gamma, g.c2_gamma, sh.a_L, sh.b_L, sh.eps_L, sh.a_sigma_L, sh.d_L)
    # with the look-ahead, explicit Euler is the semi-implicit scheme: its limit
    assert leader_dt_limit(robust) == pytest.approx(euler_dt_limit(c, k, "semi-implicit"))
    assert leader_dt_limit(off) == pytest.approx(euler_dt_limit(c, k, "euler"))
    assert leader_dt_limit(robust) != pytest.approx(leader_dt_limit(off))


def test_the_ring_mode_keeps_its_own_euler_treatment():
    # model.law = "robust" with [rings] is the ring mode (its own Euler gains), without the look-ahead
    import tomllib
    from pathlib import Path

    import flockform.scenario as scenario_pkg

    path = Path(scenario_pkg.__file__).parent / "builtin" / "multi-circle-triangle.toml"
    data = tomllib.loads(path.read_text())
    data["model"] = {"law": "robust"}
    data["simulation"] = {**data["simulation"], "integrator": "euler"}
    cfg = parse_config(data)
    assert cfg.model.options.euler_lookahead is False
    assert parse_config({"agents": {"n": 9}, "model": {"law": "robust"}, "simulation": {"integrator": "euler"}}).model.options.euler_lookahead is True
