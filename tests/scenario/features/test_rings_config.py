"""The authors' multi-circle variant, the ranked-ring (robust) action, their starts and the settled ring metric."""

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from flockform import run_scenario
from flockform.scenario.config import ConfigError
from flockform.params import BatchParams, ControllerParams
from flockform.terms.ring_actions import AuthorsPiecewiseAction, RankedRingAction, phi_authors_piecewise, rank_rings
from flockform.metrics.rings import held_from, ring_metrics
from flockform.scenario.features.rings import annulus_positions, ring_action, ring_basins, ring_plan
from flockform.rings import plan_rings
from flockform.scenario.builtin import get_config, scenario_names
from flockform.trajectory import Trajectory

PLAN = plan_rings(3, 5.0, counts=[11, 18, 26], kappa=1.07, d_eps=1.5)
AUTHORS = ["multi-circle-triangle-authors", "multi-circle-pentagon-authors", "multi-circle-hexagon-authors", "authors-multi-circle-3-14-25-36"]


def _sig(z, eps=0.1):
    return (math.sqrt(1 + eps * z * z) - 1) / eps


def _phi_by_hand(x, a, b):
    """φ of eq. 5 for a = b (c = 0): ½ (a + b) x / √(1 + x²)."""
    return 0.5 * (a + b) * x / math.sqrt(1 + x * x)


# --- the authors' fixed piecewise action ---------------------------------------------


def test_authors_action_has_no_bump_and_one_slope():
    radii = np.array([5.0, 15.0, 25.0])
    cut = radii[:-1] + radii[0]  # 10, 20
    d_a, r_a = [_sig(r) for r in radii], [_sig(c) for c in cut]
    for z, ring in ((_sig(7.0), 0), (_sig(9.99), 0), (_sig(10.01), 1), (_sig(19.0), 1), (_sig(40.0), 2)):
        got = phi_authors_piecewise(np.array(z), d_a, r_a, 5.0, 5.0, 5.0)
        assert got == pytest.approx(_phi_by_hand((z - d_a[ring]) / 5.0, 5.0, 5.0), rel=1e-12)
    # no bump: just below the cut-off the pull back to ring 1 is the full sigmoid, not ~0
    below = phi_authors_piecewise(np.array(_sig(9.999)), d_a, r_a, 5.0, 5.0, 5.0)
    assert below > 0.5 * _phi_by_hand((_sig(10.0) - d_a[0]) / 5.0, 5.0, 5.0) > 0
    above = phi_authors_piecewise(np.array(_sig(10.001)), d_a, r_a, 5.0, 5.0, 5.0)
    assert above < 0  # pushed out to ring 2


def test_authors_action_own_slope_divides_by_each_ring_radius():
    radii = np.array([5.0, 15.0, 25.0])
    d_a, r_a = [_sig(r) for r in radii], [_sig(c) for c in radii[:-1] + 5.0]
    z = _sig(17.0)
    got = phi_authors_piecewise(np.array(z), d_a, r_a, 5.0, 5.0, radii)
    assert got == pytest.approx(_phi_by_hand((z - d_a[1]) / 15.0, 5.0, 5.0), rel=1e-12)


def test_authors_action_rejects_a_cutoff_outside_the_next_ring():
    with pytest.raises(ValueError, match="d_Li < r_Li"):
        AuthorsPiecewiseAction(np.array([5.0, 8.0]), np.array([10.0]))


# --- ranked rings --------------------------------------------------------------------


def test_rank_rings_by_hand():
    dist = np.array([[9.0, 1.0, 30.0, 2.0, 15.0, 3.0]])
    alive = np.ones_like(dist, dtype=bool)
    np.testing.assert_array_equal(rank_rings(dist, alive, [2, 3, 1]), [[1, 0, 2, 0, 1, 1]])
    alive[0, 1] = False  # a failed agent leaves its slot: the next one moves in
    assert rank_rings(dist, alive, [2, 3, 1])[0, 3] == 0 and rank_rings(dist, alive, [2, 3, 1])[0, 5] == 0


def test_rank_rings_is_an_optimal_assignment_like_linear_sum_assignment():
    rng = np.random.default_rng(5)
    counts = PLAN.counts
    slot_radius = np.repeat(PLAN.radii, counts)
    for _ in range(5):
        dist = np.abs(rng.normal(0, 60, size=PLAN.total))
        ring = rank_rings(dist[None], np.ones((1, PLAN.total), bool), counts)[0]
        np.testing.assert_array_equal(np.bincount(ring, minlength=PLAN.n_rings), counts)
        cost = np.abs(dist[:, None] - slot_radius[None, :])
        rows, cols = linear_sum_assignment(cost)
        assert np.abs(dist - PLAN.radii[ring]).sum() == pytest.approx(cost[rows, cols].sum(), rel=1e-12)


class _Ctx:
    def __init__(self, active):
        self.params = BatchParams.from_params(ControllerParams(), batch=1)
        self.active = active


def test_ranked_action_is_zero_on_each_agents_own_ring_and_has_no_cutoff():
    act = RankedRingAction(PLAN.radii, PLAN.counts)
    ctx = _Ctx(np.ones((1, PLAN.total), bool))
    eps_L = float(ctx.params.eps_L[0])
    dist = np.repeat(PLAN.radii, PLAN.counts)[None]  # everyone on its planned ring
    z = (np.sqrt(1 + eps_L * dist**2) - 1) / eps_L
    np.testing.assert_allclose(act(z, 0.0, ctx), 0.0, atol=1e-12)
    # the outermost agent far away is pulled in towards ring 4, with the shared slope a_σL / d_αL1
    far = dist.copy()
    far[0, -1] = 80.0
    zf = (np.sqrt(1 + eps_L * far**2) - 1) / eps_L
    d4, d1 = _sig(PLAN.radii[-1], eps_L), _sig(PLAN.radii[0], eps_L)
    a_L, b_L = float(ctx.params.a_L[0]), float(ctx.params.b_L[0])
    x = (zf[0, -1] - d4) / d1
    c = abs(a_L - b_L) / math.sqrt(4 * a_L * b_L)
    want = 0.5 * ((a_L + b_L) * (x + c) / math.sqrt(1 + (x + c) ** 2) + (a_L - b_L))
    assert act(zf, 0.0, ctx)[0, -1] == pytest.approx(want, rel=1e-12) and want > 0


def test_ranked_action_with_fixed_targets_ignores_the_current_order():
    fixed = np.zeros((1, PLAN.total), dtype=int)
    act = RankedRingAction(PLAN.radii, PLAN.counts, fixed=fixed)
    ctx = _Ctx(np.ones((1, PLAN.total), bool))
    z = np.full((1, PLAN.total), _sig(PLAN.radii[0]))
    np.testing.assert_allclose(act(z, 0.0, ctx), 0.0, atol=1e-12)


# --- the authors' start --------------------------------------------------------------


def test_annulus_start_keeps_the_minimum_distance_and_the_counts():
    plan = ring_plan(get_config("authors-multi-circle-3-14-25-36"))
    cut = plan.radii[:-1] + plan.radii[0]
    q = annulus_positions(plan, None, np.zeros(2), np.random.default_rng(1), radius="uniform", min_distance=4.0, cutoffs=cut)
    gap = np.linalg.norm(q[:, None] - q[None], axis=-1) + np.eye(len(q)) * 1e9
    assert gap.min() >= 4.0
    lo, hi = ring_basins(plan, cut)
    r = np.linalg.norm(q, axis=-1)
    ring = np.repeat(np.arange(plan.n_rings), plan.counts)
    assert np.all((r >= lo[ring]) & (r <= hi[ring]))


def test_uniform_radius_start_puts_more_agents_near_the_inner_edge_than_the_area_start():
    plan = PLAN
    rng_u, rng_a = np.random.default_rng(2), np.random.default_rng(2)
    draws_u = np.concatenate([np.linalg.norm(annulus_positions(plan, 4.0, np.zeros(2), rng_u, radius="uniform"), axis=-1) for _ in range(200)])
    draws_a = np.concatenate([np.linalg.norm(annulus_positions(plan, 4.0, np.zeros(2), rng_a), axis=-1) for _ in range(200)])
    ring = np.tile(np.repeat(np.arange(plan.n_rings), plan.counts), 200)
    off_u = draws_u - plan.radii[ring]
    off_a = draws_a - plan.radii[ring]
    # uniform radius on [d − 4, d + 4]: mean offset 0; uniform by area: mean offset 16/(3 d) > 0 on every ring
    assert abs(off_u[ring == 3].mean()) < 0.1
    assert off_a[ring == 3].mean() == pytest.approx(16 / (3 * plan.radii[3]), abs=0.1)


def test_an_impossible_minimum_distance_is_an_error():
    with pytest.raises(ValueError, match="min_distance"):
        annulus_positions(PLAN, 0.5, np.zeros(2), np.random.default_rng(0), min_distance=50.0)


# --- scenarios and config -----------------------------------------------------------


def test_authors_scenarios_are_registered_and_use_their_settings():
    assert set(AUTHORS) <= set(scenario_names())
    for name in AUTHORS:
        cfg = get_config(name)
        assert (cfg.rings.action, cfg.rings.cutoffs, cfg.rings.init, cfg.rings.annulus_radius, cfg.rings.min_distance) == ("authors", "authors", "annulus", "uniform", 4.0)
        assert cfg.leader.t0 == 1.0 and cfg.shape.a_L == cfg.shape.b_L == 5.0
        act = ring_action(cfg)
        plan = ring_plan(cfg)
        np.testing.assert_allclose(act.cutoffs, plan.radii[:-1] + plan.radii[0])
    cfg = get_config("authors-multi-circle-3-14-25-36")
    assert list(ring_plan(cfg).counts) == [3, 14, 25, 36] and cfg.shape.kappa == 1.5
    assert (cfg.gains.c1_alpha, cfg.gains.c2_alpha, cfg.gains.c1_gamma, cfg.gains.c2_gamma) == (20.0, 3.0, 15.0, 6.0)


def test_authors_cutoffs_beyond_the_next_ring_are_a_config_error():
    # 12 agents on ring 1 (radius 5): d = 2 sin(π/12) 5 = 2.588, ring 2 (20 agents) at 8.27 < 5 + 5;
    # Assumption 4 holds (1.07 d = 2.77 < 3.27)
    over = {"rings.first_count": 12, "rings.counts": [20], "rings.amplitudes": [1.0], "agents.n": 32}
    get_config("multi-circle-triangle", over)
    with pytest.raises(ConfigError, match="rings.cutoffs"):
        get_config("multi-circle-triangle", over | {"rings.cutoffs": "authors"})


def test_uniform_agents_start_has_the_configured_std():
    res = run_scenario("multi-circle-triangle", seeds=[0, 1, 2, 3], overrides={"initial.kind": "uniform", "simulation.t_final": 0.1})
    q0 = res.trajectory.q[0]
    half = math.sqrt(3) * 60.0
    assert np.all(np.abs(q0) <= half)
    assert q0.std() == pytest.approx(60.0, rel=0.1)


def test_robust_run_settles_every_ring_of_a_hexagon():
    over = {"rings.action": "ranked", "gains.c2_gamma": 1.0, "shape.b_L": 6.0, "simulation.t_final": 120.0, "leader.t0": 200.0}
    (m,) = run_scenario("multi-circle-hexagon", seeds=[1_000_001], overrides=over).metrics
    assert m["rings_settled"] and m["settled"] and m["final_ring_counts"] == [6, 14, 22, 30]
    assert m["time_to_settle_s"] <= 110.0
    assert m["min_adjacent_distance_ratio_after_settle"] >= 0.7


# --- settled metric ------------------------------------------------------------------


def _on_rings(rng, plan):
    pts = []
    for n, r in zip(plan.counts, plan.radii):
        a = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(n) / n
        pts.append(np.stack([r * np.cos(a), r * np.sin(a)], axis=-1))
    return np.concatenate(pts)


def _trajectory(q, p):
    T, B, N, _ = q.shape
    return Trajectory(
        t=np.arange(T, dtype=float),
        q=q,
        p=p,
        alive=np.ones((T, B, N), dtype=bool),
        leader_q=np.zeros((T, 2)),
        leader_p=np.zeros((T, 2)),
        d_L=np.full((T, B), 5.0),
        spacing=np.full((T, B), PLAN.spacing),
        n_agents=np.full((T, B), N),
        params=BatchParams.from_params(ControllerParams(), batch=B),
        dt=1.0,
        stride=1,
    )


def test_settled_needs_the_rings_formed_and_at_rest_to_the_end_for_the_hold_window():
    rng = np.random.default_rng(0)
    good = _on_rings(rng, PLAN)
    T = 30
    q = np.broadcast_to(good, (T, 3) + good.shape).copy()
    p = np.zeros_like(q)
    q[:5, 0, 0] *= 3.0  # member 0: agent off its ring for t < 5 → settles at 5 s
    p[:, 1, 4] = [0.0, 0.5]  # member 1: one agent moves at 0.5 m/s > 0.01 d per second the whole time
    q[22:, 2, 0] *= 3.0  # member 2: agent leaves at 22 s → not settled at the end
    m = ring_metrics(_trajectory(q, p), PLAN, hold_s=10.0)
    assert [x["rings_settled"] for x in m] == [True, False, False]
    assert [x["settled"] for x in m] == [True, False, False]
    assert m[0]["time_to_settle_s"] == 5.0 and m[1]["time_to_settle_s"] is None
    assert m[0]["min_adjacent_distance_ratio_after_settle"] == pytest.approx(1.0, rel=1e-9)
    # a slow agent below 0.01 d per second does not break it
    p[:, 1, 4] = [0.0, 0.009 * PLAN.spacing]
    assert ring_metrics(_trajectory(q, p), PLAN, hold_s=10.0)[1]["rings_settled"]


def test_held_from_needs_the_whole_window():
    t = np.arange(10.0)
    mask = np.zeros((10, 2), bool)
    mask[3:, 0] = True  # holds from 3 to 9: 6 s
    mask[8:, 1] = True  # 1 s
    assert held_from(t, mask, 5.0) == [3.0, None]
    assert held_from(t, mask, 1.0) == [3.0, 8.0]


def test_rate_experiment_reports_every_method_and_scenario():
    from flockform.report.experiments.rings import RATE_METHODS, multi_circle_rates
    from flockform.report.model import Budget

    res = multi_circle_rates(Budget(time_scale=0.05, rate_seeds=2))
    (table,) = res.tables
    assert len(table.rows) == sum(len(scen) for _, scen, _ in RATE_METHODS)
    assert all(row[2].endswith("%)") and "/2 " in row[2] for row in table.rows)
    # 10 s runs cannot settle: every "rings form" claim reads not held
    assert not any(c.held for c in res.claims)


def test_robust_ring_settings_replace_the_scenarios_own_and_leave_other_tables_alone():
    from flockform.scenario.features.rings_config import apply_robust_rings, robust_ring_overrides

    data = {"model": {"law": "robust"}, "rings": {"action": "switching", "first_count": 3}, "gains": {"c2_gamma": 11.2, "c1_gamma": 4.3}, "shape": {"a_L": 2.0},
            "simulation": {"integrator": "semi-implicit"}}
    out = apply_robust_rings(data)
    assert out["rings"] == {"action": "ranked", "slope": "shared", "assignment": "rank", "first_count": 3}
    assert out["gains"] == {"c2_gamma": 1.0, "c1_gamma": 4.3} and out["shape"]["b_L"] == 4.0
    paper_alpha = {"alpha_sigmoid": "paper", "alpha_unit_repulsion": False, "leader_feedforward": False}
    assert out["model"] == {"law": "robust", **paper_alpha, "c2_gamma_tangential": 1.0}
    assert data["rings"]["action"] == "switching"  # not changed in place
    # explicit Euler, here the default integrator of a table that names none: split damping and a capped c1α
    euler = apply_robust_rings({k: v for k, v in data.items() if k != "simulation"})
    assert euler["gains"]["c2_gamma"] == 3.0 and euler["model"]["c2_gamma_tangential"] == 1.0
    assert 0 < euler["gains"]["c1_alpha"] < 8.1  # below the default c1α of [gains]
    assert apply_robust_rings({"model": {"law": "paper"}, "rings": {}}) == {"model": {"law": "paper"}, "rings": {}}
    assert apply_robust_rings({"model": {"law": "robust"}}) == {"model": {"law": "robust"}}  # no rings: nothing to do
    assert robust_ring_overrides() == {"rings.action": "ranked", "rings.slope": "shared", "rings.assignment": "rank", "gains.c2_gamma": 1.0, "shape.b_L": 6.0}


def test_initial_assignment_fixes_the_ranks_of_the_start():
    from flockform.scenario.runner import initial_state

    cfg = get_config("multi-circle-pentagon", {"rings.action": "ranked", "rings.assignment": "initial"})
    plan = ring_plan(cfg)
    state = initial_state(cfg, [7, 8])
    act = ring_action(cfg, plan, state)
    dist = np.linalg.norm(state.q, axis=-1)
    for b in range(2):
        order = np.argsort(dist[b])
        np.testing.assert_array_equal(act.fixed[b, order], np.repeat(np.arange(plan.n_rings), plan.counts))
    with pytest.raises(ValueError, match="initial state"):
        ring_action(cfg, plan)



# --- the robust ring mode under explicit Euler -------------------------------------------

TABLE3 = ("multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon")


def _euler_radius_without_rotation(cfg):
    """Spectral radius of one explicit-Euler step at the formed rings, the neutral rotation (eigenvalue 1) left out."""
    from flockform.engine.stability import step_matrix
    from flockform.scenario.features.rings import ring_jacobians

    ev = np.linalg.eigvals(step_matrix(*ring_jacobians(cfg), cfg.simulation.dt, "euler"))
    return float(np.abs(ev[np.abs(ev - 1) > 1e-7]).max())


@pytest.mark.parametrize("name", TABLE3)
def test_robust_euler_gains_are_stable_for_the_whole_formation_and_the_old_ones_are_not(name):
    euler = {"model.law": "robust", "simulation.integrator": "euler"}
    new = get_config(name, euler)
    old = get_config(name, euler | {"rings.robust_gains": "semi-implicit"})
    assert (new.gains.c2_gamma, new.model.c2_gamma_tangential) == (3.0, 1.0)
    assert (old.gains.c2_gamma, old.gains.c1_alpha) == (1.0, get_config(name).gains.c1_alpha)
    assert _euler_radius_without_rotation(new) < 0.99
    assert _euler_radius_without_rotation(old) > 1.1


def test_robust_euler_c1_alpha_is_three_quarters_of_the_alpha_mode_bound_by_hand():
    # triangle: d = 8.6603, κ = 1.07, ε = 0.1, h = 0.2, a = b = 5, c2α = 2.4, tangential damping 1, dt = 0.1
    d = 10 * math.sin(math.pi / 3)
    x = (_sig(d) / _sig(1.07 * d) - 0.2) / 0.8
    a_ij = 0.5 * (1 + math.cos(math.pi * x))
    k_per_c1 = 4 * a_ij * 5.0 * d * d / (1 + 0.1 * d * d)
    want = 0.75 * (1 + 4 * 2.4 * a_ij) / (0.1 * k_per_c1)
    cfg = get_config("multi-circle-triangle", {"model.law": "robust", "simulation.integrator": "euler"})
    assert cfg.gains.c1_alpha == pytest.approx(want, rel=1e-9)
    half = get_config("multi-circle-triangle", {"model.law": "robust", "simulation.integrator": "euler", "rings.euler_margin": 0.5})
    assert half.gains.c1_alpha == pytest.approx(want * 0.5 / 0.75, rel=1e-9)
    # the radial γ mode of every ring (shared slope a_σL / d_αL1) is Euler-stable with c2γ = 3: dt k_i < c2γ
    c_L = 3 / math.sqrt(72)  # |a_L − b_L| / sqrt(4 a_L b_L), a_L = 3, b_L = 6
    slope = 0.5 * 9 / _sig(5.0) * (1 + c_L * c_L) ** -1.5
    for r in (5.0, 15.3696, 24.9362, 35.9237):
        assert 0.1 * 4.3 * slope * r * r / (1 + 0.1 * r * r) < 3.0


def test_semi_implicit_robust_rings_keep_their_gains():
    cfg = get_config("multi-circle-triangle", {"model.law": "robust"})
    assert cfg.simulation.integrator == "semi-implicit"
    assert (cfg.gains.c1_alpha, cfg.gains.c2_gamma, cfg.model.c2_gamma_tangential, cfg.shape.b_L) == (6.6, 1.0, 1.0, 6.0)
    forced = get_config("multi-circle-triangle", {"model.law": "robust", "rings.robust_gains": "euler"})
    assert forced.gains.c2_gamma == 3.0 and forced.gains.c1_alpha < 6.6
    with pytest.raises(ConfigError, match="robust_gains"):
        get_config("multi-circle-triangle", {"rings.robust_gains": "fast"})


def test_an_explicit_euler_triangle_seed_settles_with_the_euler_gains_only():
    over = {"model.law": "robust", "simulation.integrator": "euler", "simulation.t_final": 100.0, "leader.t0": 200.0, "simulation.backend": "numba"}
    (m,) = run_scenario("multi-circle-triangle", seeds=[1_000_003], overrides=over).metrics
    assert m["rings_settled"] and m["final_ring_counts"] == [3, 11, 18, 26]
    assert m["min_adjacent_distance_ratio_after_settle"] >= 0.7
    (old,) = run_scenario("multi-circle-triangle", seeds=[1_000_003], overrides=over | {"rings.robust_gains": "semi-implicit"}).metrics
    assert not old["rings_settled"]
