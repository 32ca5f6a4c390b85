"""The cell-list neighbour search and the kernels that use it equal brute force / the dense reference."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.engine.fused import simulate_fused
from flockform.engine.reference import simulate
from flockform.scenario import runner
from flockform.terms.alpha_numba import NumbaAlphaTerm, NumbaGammaTerm
from flockform.terms.cells import build_cells, cell_hash, cell_work, closest_pair_sq, neighbour_pairs
from flockform.terms.control import AlphaTerm, GammaTerm, StepContext
from flockform.terms.kernels import CELL_MIN_N, ramp_bump
from flockform.supervisors.failures import FailureSchedule
from flockform.formation import Formation
from flockform.leader import StationaryThenConstant
from flockform.pairs import DensePairs
from flockform.params import BatchParams, ControllerParams
from flockform.state import State

TOL = 1e-10


def brute_pairs(q, sensed, cutoff):
    """Every sensed pair i < j closer than ``cutoff``, by testing all of them."""
    n = q.shape[0]
    i, j = np.triu_indices(n, k=1)
    dist = np.linalg.norm(q[j] - q[i], axis=1)
    keep = (dist < cutoff) & sensed[i] & sensed[j]
    return set(zip(i[keep].tolist(), j[keep].tolist()))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("layout", ["uniform", "clustered", "line", "spread"])
def test_neighbour_pairs_equal_brute_force(dim, layout):
    rng = np.random.default_rng(dim * 10 + len(layout))
    n = 400
    if layout == "uniform":
        q = rng.uniform(0.0, 10.0, (n, dim))
    elif layout == "clustered":  # most agents in one cell, a few far away
        q = np.concatenate([rng.normal(0.0, 0.3, (n - 20, dim)), rng.uniform(-50, 50, (20, dim))])
    elif layout == "line":  # zero extent in every axis but one
        q = np.zeros((n, dim))
        q[:, 0] = rng.uniform(0.0, 30.0, n)
    else:  # extent / cutoff so large that the grid must widen its cells
        q = rng.uniform(-1e6, 1e6, (n, dim))
        q[:50] = rng.uniform(0.0, 2.0, (50, dim))
    sensed = rng.random(n) > 0.15
    cutoff = 1.1
    ok, pairs = neighbour_pairs(q, sensed, cutoff, 2 * n)
    assert ok
    expected = brute_pairs(q, sensed, cutoff)
    assert len(expected) > 10
    got = [tuple(x) for x in pairs.tolist()]
    assert len(got) == len(set(got))
    assert set(got) == expected


def brute_closest_sq(q, sensed):
    """Smallest ``Σ_k (q_jk − q_ik)²`` over sensed pairs i < j, by testing all of them (in that arithmetic)."""
    idx = np.flatnonzero(sensed)
    best = np.inf
    for a, i in enumerate(idx):
        for j in idx[a + 1 :]:
            sq = 0.0
            for k in range(q.shape[1]):
                sq += (q[j, k] - q[i, k]) ** 2
            best = min(best, sq)
    return best


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("layout", ["uniform", "clustered", "spread", "far-apart"])
def test_closest_pair_equals_brute_force_bit_for_bit(dim, layout):
    rng = np.random.default_rng(dim * 7 + len(layout))
    n = 150
    if layout == "uniform":
        q = rng.uniform(0.0, 10.0, (n, dim))
    elif layout == "clustered":
        q = np.concatenate([rng.normal(0.0, 0.3, (n - 20, dim)), rng.uniform(-50, 50, (20, dim))])
    elif layout == "spread":  # the grid must widen its cells
        q = rng.uniform(-1e6, 1e6, (n, dim))
    else:  # no pair within the first side: the side is doubled many times
        q = 40.0 * np.stack(np.meshgrid(*[np.arange(6.0)] * dim), axis=-1).reshape(-1, dim)[:n]
        q += rng.uniform(0.0, 1.0, q.shape)
    sensed = rng.random(q.shape[0]) > 0.2
    work, slices = cell_work(q.shape[0], 2 * q.shape[0]), np.empty((2, 27), dtype=np.int64)
    for cutoff in (0.05, 1.0, 7.0):
        sq, side = closest_pair_sq(q, sensed, cutoff, 2 * q.shape[0], work, slices)
        assert sq == brute_closest_sq(q, sensed)
        assert sq < side * side and side >= cutoff


def test_closest_pair_of_fewer_than_two_or_non_finite():
    work, slices = cell_work(5, 64), np.empty((2, 27), dtype=np.int64)
    q = np.arange(10.0).reshape(5, 2)
    one = np.array([False, True, False, False, False])
    assert closest_pair_sq(q, one, 1.0, 64, work, slices)[0] == np.inf
    q[3, 1] = np.nan
    assert np.isnan(closest_pair_sq(q, np.ones(5, dtype=bool), 1.0, 64, work, slices)[0])


def test_build_cells_sorts_every_sensed_agent_once():
    rng = np.random.default_rng(1)
    q = rng.uniform(0.0, 5.0, (300, 3))
    sensed = rng.random(300) > 0.3
    ok, order, cell_of, starts, dims, coords, hashed = build_cells(q, sensed, 0.7, 10_000)
    assert ok and not hashed
    assert sorted(order.tolist()) == np.flatnonzero(sensed).tolist()
    assert starts[0] == 0 and starts[-1] == sensed.sum()
    assert np.all(np.diff(cell_of) >= 0)  # sorted by cell
    assert np.prod(dims) == starts.size - 1
    assert dims.tolist() == [8, 8, 8]  # side 0.7 over an extent just below 5
    # integer coordinates by hand: floor((q − min) / 0.7), and the slot they name
    lo = q[sensed].min(axis=0)
    np.testing.assert_array_equal(coords, np.floor((q[order] - lo) / 0.7).astype(np.int64))
    np.testing.assert_array_equal(cell_of, coords[:, 0] + 8 * (coords[:, 1] + 8 * coords[:, 2]))
    for c in np.unique(cell_of):  # agents of one cell lie within one cell width of each other along every axis
        members = q[order[starts[c] : starts[c + 1]]]
        assert np.all(np.ptp(members, axis=0) <= 0.7 + 1e-12)


def test_sparse_swarm_hashes_cells_of_side_r():
    """A grid beyond max_cells keeps cells of side r and hashes them into buckets (exact search)."""
    rng = np.random.default_rng(3)
    n = 500
    q = np.concatenate([rng.uniform(0.0, 4.0, (n - 100, 2)), rng.uniform(-1e5, 1e5, (100, 2))])
    sensed = np.ones(n, dtype=bool)
    ok, order, cell_of, starts, dims, coords, hashed = build_cells(q, sensed, 1.0, 2 * n)
    assert ok and hashed
    assert starts.size - 1 == 1024  # smallest power of two >= 2 M
    np.testing.assert_array_equal(coords[:, :2], np.floor((q[order] - q.min(axis=0)) / 1.0).astype(np.int64))
    assert np.all(np.diff(cell_of) >= 0)
    for c in np.unique(cell_of):  # every agent of a bucket has a cell hashing to that bucket
        rows = slice(starts[c], starts[c + 1])
        assert all(cell_hash(x, y, z, 1023) == c for x, y, z in coords[rows].tolist())
    ok, pairs = neighbour_pairs(q, sensed, 1.0, 2 * n)
    assert {tuple(x) for x in pairs.tolist()} == brute_pairs(q, sensed, 1.0)


def test_build_cells_refuses_non_finite_positions():
    q = np.zeros((5, 2))
    q[3, 1] = np.nan
    ok, *_ = build_cells(q, np.ones(5, dtype=bool), 1.0, 100)
    assert not ok
    q[3, 1] = 1.0
    q[4] = np.inf
    ok, *_ = build_cells(q, np.array([True, True, True, True, False]), 1.0, 100)
    assert ok  # the unsensed agent is ignored


def _varied(batch: int) -> BatchParams:
    eps = [0.1, 0.3, 0.05]
    h = [0.2, 0.5, 0.8]
    kappa = [1.2, 1.5, 1.9]
    return BatchParams.from_params(
        [ControllerParams().with_vector([eps[b % 3], h[b % 3], kappa[b % 3]], ["eps", "h", "kappa"]) for b in range(batch)]
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_term_equals_dense_at_large_n(dim):
    rng = np.random.default_rng(40 + dim)
    B, N = 3, max(CELL_MIN_N, 250)
    params = _varied(B)
    # d = 1.0 fixed: each agent has tens of neighbours in range, in the flat and ramp parts of ρ_h
    formation = Formation(d_L=np.full(B, 5.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 0.8, 1.3]))
    q = rng.uniform(-6.0, 6.0, (B, N, dim))
    p = rng.normal(0.0, 1.0, (B, N, dim))
    sensed = rng.random((B, N)) > 0.2
    ctx = StepContext(q=q, p=p, sensed=sensed, active=sensed, t=0.0, q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=params, formation=formation)
    ref = AlphaTerm(DensePairs())(ctx)
    got = NumbaAlphaTerm()(ctx)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(got, ref, rtol=0, atol=TOL)
    assert np.all(got[~sensed] == 0.0)


def test_cell_list_term_propagates_non_finite_positions_like_dense():
    B, N = 1, 300
    params = _varied(B)
    formation = Formation(d_L=np.full(B, 5.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0]))
    q = np.random.default_rng(0).uniform(-5.0, 5.0, (B, N, 2))
    q[0, 7] = np.nan
    p = np.zeros_like(q)
    sensed = np.ones((B, N), dtype=bool)
    ctx = StepContext(q=q, p=p, sensed=sensed, active=sensed, t=0.0, q_r=np.zeros((B, 2)), p_r=np.zeros((B, 2)), params=params, formation=formation)
    with np.errstate(invalid="ignore"):
        ref = AlphaTerm(DensePairs())(ctx)
    got = NumbaAlphaTerm()(ctx)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got[~np.isnan(ref)], ref[~np.isnan(ref)], rtol=0, atol=TOL)


@pytest.mark.parametrize("mode", ["removed", "frozen"])
@pytest.mark.parametrize("dim", [2, 3])
def test_engine_with_cell_list_equals_dense_under_failures(dim, mode):
    B, N = 2, 60
    params = _varied(B)
    state = State.random_normal(B, N, dim, std=2.5, seed=9)
    formation = Formation(d_L=np.full(B, 4.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.2, 0.9]))
    fail_time = np.full((B, N), np.inf)
    fail_time[:, 3] = 0.5
    fail_time[1, 40:45] = 1.2
    failures = FailureSchedule(fail_time, detection_delay=0.3, mode=mode)
    kw = dict(t_final=3.0, integrator="semi-implicit", failures=failures, formation=formation)
    leader = StationaryThenConstant(np.zeros(dim), np.full(dim, 0.3), t0=1.0)
    ref = simulate(state, params, leader, **kw)
    got = simulate(state, params, leader, terms=(NumbaAlphaTerm(cell_min_n=2), GammaTerm()), **kw)
    assert not ref.alive[-1].all()
    assert np.abs(ref.q[-1] - ref.q[0]).max() > 0.1
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=TOL)


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("dim", [2, 3])
def test_fused_cell_list_equals_reference_engine(dim, integrator):
    B, N = 2, 80
    params = _varied(B)
    state = State.random_normal(B, N, dim, std=2.0, seed=5)
    formation = Formation(d_L=np.full(B, 4.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.4]))
    leader = StationaryThenConstant(np.zeros(dim), np.full(dim, 0.4), t0=0.5)
    # A swarm this dense amplifies round-off exponentially (any two summation
    # orders drift apart, the all-pairs kernel too), so compare 10 steps.
    kw = dict(t_final=1.0, integrator=integrator, formation=formation, record_every=2)
    ref = simulate(state, params, leader, **kw)
    got = simulate_fused(state, params, leader, pair_search="cells", **kw)
    assert np.abs(ref.p[-1]).max() > 0.1
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=TOL)
    serial = simulate_fused(state, params, leader, pair_search="cells", parallel=False, **kw)
    np.testing.assert_array_equal(serial.q, got.q)


def test_obstacle_scenario_with_cell_list_equals_dense(monkeypatch):
    over = {"simulation.t_final": 6.0}
    ref = runner.run_scenario("obstacles-moving-leader", overrides=over)
    monkeypatch.setattr(runner, "default_terms", lambda *args, **kwargs: (NumbaAlphaTerm(cell_min_n=2), GammaTerm()))
    got = runner.run_scenario("obstacles-moving-leader", overrides=over)
    np.testing.assert_allclose(got.trajectory.q, ref.trajectory.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.trajectory.p, ref.trajectory.p, rtol=0, atol=TOL)


def test_ramp_polynomial_equals_cos():
    y = np.linspace(0.0, 1.0, 20001)
    got = np.array([ramp_bump(v) for v in y])
    np.testing.assert_allclose(got, 0.5 * (1.0 + np.cos(np.pi * y)), rtol=0, atol=1e-15)
    assert ramp_bump(0.0) == pytest.approx(1.0, abs=1e-16) and abs(ramp_bump(1.0)) < 1e-16


def test_auto_backend_rule_and_forcing():
    from flockform.terms.backends import DENSE_MAX_N, DENSE_MAX_PAIRS, default_terms, resolve_backend

    assert resolve_backend("auto", 1, 8) == "dense"
    assert resolve_backend("auto", 1, DENSE_MAX_N - 1) == "dense"
    assert resolve_backend("auto", 1, DENSE_MAX_N) == "numba"
    n = 100
    assert resolve_backend("auto", DENSE_MAX_PAIRS // (n * n), n) == "dense"
    assert resolve_backend("auto", DENSE_MAX_PAIRS // (n * n) + 1, n) == "numba"
    for forced in ("dense", "kdtree", "numba"):
        assert resolve_backend(forced, 1000, 10**6) == forced
    assert isinstance(default_terms("auto", batch=1, n_agents=10**5)[0], NumbaAlphaTerm)
    with pytest.raises(ValueError, match="needs the batch size"):
        default_terms("auto")
    with pytest.raises(ValueError, match="backend must be one of"):
        resolve_backend("gpu", 1, 10)


@pytest.mark.parametrize("dim", [2, 3])
def test_numba_gamma_term_equals_numpy(dim):
    rng = np.random.default_rng(70 + dim)
    B, N = 3, 500
    params = _varied(B)
    formation = Formation(d_L=np.array([5.0, 3.0, 8.0]), n_agents=np.full(B, N))
    q = rng.normal(0.0, 6.0, (B, N, dim))
    p = rng.normal(0.0, 1.0, (B, N, dim))
    alive = np.ones((B, N), dtype=bool)
    ctx = StepContext(q=q, p=p, sensed=alive, active=alive, t=0.0, q_r=rng.normal(size=(B, dim)), p_r=rng.normal(size=(B, dim)), params=params, formation=formation)
    ref = GammaTerm()(ctx)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(NumbaGammaTerm()(ctx), ref, rtol=0, atol=TOL)


def test_resource_check_follows_the_auto_backend():
    from flockform.errors import ResourceLimitError
    from flockform.scenario.builtin import resolve_config
    from flockform.scenario.resources import check_resources, metrics_bytes

    big = {"agents.n": 7328, "failures.count": 0, "simulation.record_every": 1000}
    check_resources(resolve_config("polygon-failures", big), 1)  # auto -> numba: no (N, N) arrays
    with pytest.raises(ResourceLimitError, match="dense fits at most"):
        check_resources(resolve_config("polygon-failures", big | {"simulation.backend": "dense"}), 1)
    assert metrics_bytes(1, 100_000, 2) == 8 * 100_000 * 42  # k-d tree metrics: O(N)


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_kernels_follow_the_authors_law(dim):
    from flockform.law import LawOptions

    rng = np.random.default_rng(90 + dim)
    B, N = 2, 300
    params = _varied(B)
    formation = Formation(d_L=np.array([4.0, 6.0]), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.4]))
    q = rng.uniform(-6.0, 6.0, (B, N, dim))
    p = rng.normal(0.0, 1.0, (B, N, dim))
    alive = np.ones((B, N), dtype=bool)
    ctx = StepContext(q=q, p=p, sensed=alive, active=alive, t=0.0, q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=params, formation=formation)
    ref = AlphaTerm(DensePairs(), sigmoid="authors")(ctx)
    assert np.abs(ref - AlphaTerm(DensePairs())(ctx)).max() > 1e-3  # the law differs from the paper's
    np.testing.assert_allclose(NumbaAlphaTerm(sigmoid="authors")(ctx), ref, rtol=0, atol=TOL)
    from flockform.terms.control import SingleCircleAction

    action = SingleCircleAction(sigmoid="authors")
    np.testing.assert_allclose(NumbaGammaTerm(action=action)(ctx), GammaTerm(action=action)(ctx), rtol=0, atol=TOL)
    state = State(q=q, p=np.zeros_like(q), alive=alive)
    law = LawOptions(alpha_sigmoid="authors", leader_sigmoid="authors")
    from flockform.leader import Stationary
    from flockform.terms.backends import default_terms

    # dense swarm: round-off grows exponentially, so compare 5 steps
    kw = dict(t_final=0.5, integrator="semi-implicit", formation=formation, record_every=5)
    ref_run = simulate(state, params, Stationary(np.zeros(dim)), terms=default_terms("dense", law), **kw)
    got_run = simulate_fused(state, params, Stationary(np.zeros(dim)), pair_search="cells", law=law, **kw)
    np.testing.assert_allclose(got_run.q, ref_run.q, rtol=0, atol=TOL)


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_kernels_follow_the_robust_law(dim):
    """Unit-vector α repulsion, split leader damping and the leader feedforward in the cell-list paths."""
    from flockform.law import LAWS
    from flockform.terms.backends import default_terms
    from flockform.terms.control import SingleCircleAction

    law = LAWS["robust"]
    rng = np.random.default_rng(40 + dim)
    B, N = 2, 300
    params = _varied(B)
    formation = Formation(d_L=np.array([4.0, 6.0]), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.4]))
    q = rng.uniform(-6.0, 6.0, (B, N, dim))
    p = rng.normal(0.0, 1.0, (B, N, dim))
    alive = np.ones((B, N), dtype=bool)
    ctx = StepContext(q=q, p=p, sensed=alive, active=alive, t=0.0, q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=params, formation=formation)
    ref = AlphaTerm(DensePairs(), sigmoid=law.alpha_sigmoid, unit_repulsion=True)(ctx)
    assert np.abs(ref - AlphaTerm(DensePairs(), sigmoid=law.alpha_sigmoid)(ctx)).max() > 1e-3  # the repulsion differs
    np.testing.assert_allclose(NumbaAlphaTerm(sigmoid=law.alpha_sigmoid, unit_repulsion=True)(ctx), ref, rtol=0, atol=TOL)
    action = SingleCircleAction(sigmoid=law.leader_sigmoid)
    gamma = GammaTerm(action=action, tangential=0.3)
    assert np.abs(gamma(ctx) - GammaTerm(action=action)(ctx)).max() > 1e-3  # split damping differs
    np.testing.assert_allclose(NumbaGammaTerm(action=action, tangential=0.3)(ctx), gamma(ctx), rtol=0, atol=TOL)
    state = State(q=q, p=np.zeros_like(q), alive=alive)
    leader = StationaryThenConstant(np.zeros(dim), np.full(dim, 0.8), t0=0.2)
    # dense swarm: round-off grows exponentially, so compare 5 steps
    kw = dict(t_final=0.5, integrator="semi-implicit", formation=formation, record_every=5)
    ref_run = simulate(state, params, leader, terms=default_terms("dense", law), leader_feedforward=law.leader_feedforward, **kw)
    got_run = simulate_fused(state, params, leader, pair_search="cells", law=law, **kw)
    np.testing.assert_allclose(got_run.q, ref_run.q, rtol=0, atol=TOL)


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_term_on_hashed_buckets_equals_dense(dim):
    """A swarm spread so far apart that the side-r grid is hashed: the α term still equals the dense one."""
    rng = np.random.default_rng(60 + dim)
    B, N = 2, 300
    params = _varied(B)
    formation = Formation(d_L=np.full(B, 5.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.3]))
    centres = rng.uniform(-500.0, 500.0, (12, dim))
    q = centres[rng.integers(0, 12, (B, N))] + rng.normal(0.0, 1.2, (B, N, dim))
    p = rng.normal(0.0, 1.0, (B, N, dim))
    sensed = rng.random((B, N)) > 0.1
    assert build_cells(q[0], sensed[0], 1.0, 2 * N)[-1]  # hashed
    ctx = StepContext(q=q, p=p, sensed=sensed, active=sensed, t=0.0, q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=params, formation=formation)
    ref = AlphaTerm(DensePairs())(ctx)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(NumbaAlphaTerm()(ctx), ref, rtol=0, atol=TOL)


@pytest.mark.parametrize("dim", [2, 3])
def test_threaded_half_shell_sums_equal_every_pair(dim):
    """alpha_cells_parallel (half shell, a spill array per slice) equals the all-pairs kernel for any slice count."""
    from flockform.terms.kernels import alpha_cells_parallel, alpha_member, member_coefficients

    rng = np.random.default_rng(80 + dim)
    N = 700
    params = _varied(1)
    formation = Formation(d_L=np.full(1, 5.0), n_agents=np.full(1, N), fixed_spacing=np.array([1.0]))
    c = member_coefficients(params, formation.spacing, formation.d_L)[0]
    q = rng.uniform(-7.0, 7.0, (N, dim))
    p = rng.normal(0.0, 1.0, (N, dim))
    sensed = rng.random(N) > 0.1
    ref = np.zeros((N, dim))
    alpha_member(q, p, sensed, c, ref)
    assert np.abs(ref).max() > 1.0
    for n_slices in (1, 4, 7):
        got = np.zeros((N, dim))
        alpha_cells_parallel(q, p, sensed, c, got, 2 * N, n_slices)
        np.testing.assert_allclose(got, ref, rtol=0, atol=TOL)
