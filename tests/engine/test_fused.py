"""The compiled fast paths equal the plain NumPy reference engine (and kdtree equals dense)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flockform.terms.control import AlphaTerm, StepContext
from flockform.engine.reference import simulate
from flockform.terms.backends import default_terms
from flockform.supervisors.failures import FailureSchedule
from flockform.engine.fused import simulate_fused
from flockform.terms.alpha_numba import NumbaAlphaTerm
from flockform.engine.fused import record_slots
from flockform.formation import Formation
from flockform.geometry import interaction_range
from flockform.leader import Stationary, StationaryThenConstant, Waypoints
from flockform.pairs import DensePairs, KDTreePairs
from flockform.params import BatchParams, ControllerParams
from flockform.potentials import sigma_norm_scalar
from flockform.scenario.runner import run_scenario
from flockform.state import State

TOL = 1e-10

#: Per-member parameter sets, all different, within the paper's ranges.
_VARIED = {
    "c1_alpha": [8.1, 5.0, 12.0, 3.3],
    "c2_alpha": [2.3, 1.1, 4.0, 0.7],
    "c1_gamma": [6.5, 3.0, 9.0, 1.5],
    "c2_gamma": [8.0, 2.0, 5.0, 1.2],
    "a": [5.0, 2.0, 1.0, 3.0],
    "b": [5.0, 6.0, 1.5, 7.0],
    "a_L": [3.0, 1.0, 2.5, 0.5],
    "b_L": [3.0, 4.0, 2.5, 2.0],
    "eps": [0.1, 0.3, 0.05, 0.7],
    "h": [0.2, 0.5, 0.1, 0.8],
    "eps_L": [0.1, 0.2, 0.4, 0.05],
    "kappa": [1.2, 1.5, 1.1, 1.9],
    "d_L": [5.0, 3.0, 4.0, 6.0],
}


def varied_params(batch: int) -> BatchParams:
    names = list(_VARIED)
    return BatchParams.from_params([ControllerParams().with_vector([_VARIED[n][b % 4] for n in names], names) for b in range(batch)])


def leaders(dim: int):
    return [
        Stationary(np.arange(dim, dtype=float)),
        StationaryThenConstant(np.zeros(dim), np.linspace(0.3, 0.6, dim), t0=1.0),
        Waypoints(np.array([0.0, 1.5, 2.5]), np.array([np.zeros(dim), np.ones(dim), -np.ones(dim)])),
    ]


def context(q, p, sensed, params, formation) -> StepContext:
    B, _, D = q.shape
    return StepContext(q=q, p=p, sensed=sensed, active=sensed, t=0.0, q_r=np.zeros((B, D)), p_r=np.zeros((B, D)), params=params, formation=formation)


def bump_regimes(q, params, formation) -> set[str]:
    """Which pieces of ρ_h (eq. 6) the pairs of ``q`` fall in: flat, ramp, beyond."""
    d = formation.spacing
    r_alpha = sigma_norm_scalar(interaction_range(d, params.kappa), params.eps)
    diff = q[:, None] - q[:, :, None]
    z = sigma_norm_scalar(np.sqrt(np.einsum("bijd,bijd->bij", diff, diff)), params.eps[:, None, None])
    x = z / r_alpha[:, None, None]
    off = ~np.eye(q.shape[1], dtype=bool)
    regimes = set()
    regimes |= {"flat"} if np.any((x < params.h[:, None, None]) & off) else set()
    regimes |= {"ramp"} if np.any((x >= params.h[:, None, None]) & (x <= 1) & off) else set()
    regimes |= {"beyond"} if np.any(x > 1) else set()
    return regimes


@pytest.mark.parametrize("dim", [2, 3])
def test_numba_term_equals_alpha_term_with_unsensed_agents(dim):
    rng = np.random.default_rng(dim)
    B, N = 4, 15
    params = varied_params(B)
    formation = Formation(d_L=params.d_L, n_agents=np.array([15, 12, 9, 7]))
    q = rng.normal(0.0, 2.0, size=(B, N, dim))
    p = rng.normal(0.0, 1.0, size=(B, N, dim))
    sensed = rng.random((B, N)) > 0.3
    sensed[0] = True
    assert bump_regimes(q, params, formation) == {"flat", "ramp", "beyond"}
    ctx = context(q, p, sensed, params, formation)
    ref = AlphaTerm(DensePairs())(ctx)
    got = NumbaAlphaTerm()(ctx)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(got, ref, rtol=0, atol=TOL)
    assert np.all(got[~sensed] == 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_kdtree_equals_dense(dim):
    rng = np.random.default_rng(10 + dim)
    B, N = 3, 40
    params = varied_params(B)
    formation = Formation(d_L=params.d_L, n_agents=np.full(B, N))
    q = rng.normal(0.0, 2.0, size=(B, N, dim))
    p = rng.normal(0.0, 1.0, size=(B, N, dim))
    sensed = rng.random((B, N)) > 0.2
    assert bump_regimes(q, params, formation) == {"flat", "ramp", "beyond"}
    ctx = context(q, p, sensed, params, formation)
    ref = AlphaTerm(DensePairs())(ctx)
    assert np.abs(ref).max() > 1.0
    np.testing.assert_allclose(AlphaTerm(KDTreePairs())(ctx), ref, rtol=0, atol=TOL)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 20),
    dim=st.sampled_from([2, 3]),
    spread=st.floats(0.2, 6.0),
)
def test_numba_term_equals_dense_on_random_states(seed, n, dim, spread):
    rng = np.random.default_rng(seed)
    B = 3
    params = varied_params(B)
    formation = Formation(d_L=params.d_L, n_agents=np.full(B, max(n, 2)))
    q = rng.normal(0.0, spread, size=(B, n, dim))
    p = rng.normal(0.0, 1.0, size=(B, n, dim))
    sensed = rng.random((B, n)) > 0.25
    ctx = context(q, p, sensed, params, formation)
    np.testing.assert_allclose(NumbaAlphaTerm()(ctx), AlphaTerm(DensePairs())(ctx), rtol=0, atol=TOL)


@pytest.mark.parametrize("mode", ["removed", "frozen"])
@pytest.mark.parametrize("dim", [2, 3])
def test_engine_with_numba_backend_equals_dense_under_failures(dim, mode):
    B, N = 4, 10
    params = varied_params(B)
    state = State.random_normal(B, N, dim, std=3.0, seed=7)
    fail_time = np.full((B, N), np.inf)
    fail_time[:, 2] = 0.5
    fail_time[1:, 5] = 1.2
    failures = FailureSchedule(fail_time, detection_delay=0.3, mode=mode)
    kw = dict(t_final=3.0, integrator="semi-implicit", failures=failures)
    leader = leaders(dim)[1]
    ref = simulate(state, params, leader, **kw)
    got = simulate(state, params, leader, terms=default_terms("numba"), **kw)
    assert not ref.alive[-1].all()
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=TOL)


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("dim", [2, 3])
def test_fused_equals_reference_engine(dim, integrator):
    # Explicit Euler at dt = 0.1 amplifies round-off exponentially through the
    # stiff α mode, so the comparison uses 30 steps.
    B, N = 4, 12
    params = varied_params(B)
    state = State.random_normal(B, N, dim, std=3.0, seed=3)
    assert bump_regimes(state.q, params, Formation(d_L=params.d_L, n_agents=np.full(B, N))) == {"flat", "ramp", "beyond"}
    for leader in leaders(dim):
        kw = dict(t_final=3.0, dt=0.1, integrator=integrator, record_every=4)
        ref = simulate(state, params, leader, **kw)
        got = simulate_fused(state, params, leader, **kw)
        np.testing.assert_array_equal(got.t, ref.t)
        np.testing.assert_array_equal(got.leader_q, ref.leader_q)
        np.testing.assert_array_equal(got.leader_p, ref.leader_p)
        np.testing.assert_array_equal(got.leader_p_tracked, ref.leader_p_tracked)
        np.testing.assert_array_equal(got.spacing, ref.spacing)
        assert np.abs(ref.q[-1] - ref.q[0]).max() > 0.1
        np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)
        np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=TOL)


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("dim", [2, 3])
def test_fused_pair_list_gives_the_numbers_of_testing_every_pair(dim, integrator):
    # The per-member pair list (Verlet list) only changes which pairs are tested:
    # any skin gives the numbers of testing every pair at every step, bit for bit,
    # on one thread or several, over a run that forms (agents slow down, the list is reused).
    B, N = 6, 31
    params = varied_params(B)
    state = State.random_normal(B, N, dim, std=4.0, seed=11)
    kw = dict(t_final=20.0, dt=0.1, integrator=integrator, record_every=1)
    every = simulate_fused(state, params, Stationary(np.zeros(dim)), verlet_skin=0.0, **kw)
    for skin, parallel in ((0.5, True), (0.5, False), (0.05, True), (3.0, True)):
        got = simulate_fused(state, params, Stationary(np.zeros(dim)), verlet_skin=skin, parallel=parallel, **kw)
        np.testing.assert_array_equal(got.q, every.q)
        np.testing.assert_array_equal(got.p, every.p)
    per_step = np.linalg.norm(np.diff(every.q[100:], axis=0), axis=-1).max(axis=(0, 2))  # (B,)
    slow = per_step < 0.25 * interaction_range(every.spacing[0], params.kappa)  # the list (skin 0.5 r) is reused
    assert slow.sum() >= 2


def test_fused_uses_the_given_formation():
    B, N = 2, 9
    params = varied_params(B)
    state = State.random_normal(B, N, 2, std=3.0, seed=5)
    formation = Formation(d_L=np.array([4.0, 6.0]), n_agents=np.array([9, 9]), fixed_spacing=np.array([1.5, 2.5]))
    kw = dict(t_final=2.0, integrator="semi-implicit", formation=formation, record_every=100)
    ref = simulate(state, params, Stationary(), **kw)
    got = simulate_fused(state, params, Stationary(), **kw)
    assert got.q.shape[0] == 2
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)


def test_batch_member_equals_single_run():
    B, N = 3, 8
    params = varied_params(B)
    state = State.random_normal(B, N, 2, std=3.0, seed=11)
    batch = simulate_fused(state, params, Stationary(), t_final=2.0, integrator="semi-implicit")
    for b in range(B):
        one = State(q=state.q[b : b + 1], p=state.p[b : b + 1], alive=state.alive[b : b + 1])
        single = simulate_fused(one, BatchParams(**{k: v[b : b + 1] for k, v in vars(params).items()}), Stationary(), t_final=2.0, integrator="semi-implicit")
        np.testing.assert_array_equal(single.q[:, 0], batch.q[:, b])
    serial = simulate_fused(state, params, Stationary(), t_final=2.0, integrator="semi-implicit", parallel=False)
    np.testing.assert_array_equal(serial.q, batch.q)


def test_scenario_backend_numba_equals_dense():
    over = {"simulation.t_final": 4.0}
    ref = run_scenario("polygon-failures", overrides=over)
    got = run_scenario("polygon-failures", overrides=over | {"simulation.backend": "numba"})
    np.testing.assert_allclose(got.trajectory.q, ref.trajectory.q, rtol=0, atol=TOL)


def test_record_slots_keep_every_kth_and_last():
    np.testing.assert_array_equal(record_slots(5, 2), [0, -1, 1, -1, 2, 3])
    np.testing.assert_array_equal(record_slots(4, 2), [0, -1, 1, -1, 2])


def test_bad_input_is_rejected():
    params = varied_params(2)
    state = State.random_normal(2, 5, 2, seed=0)
    with pytest.raises(ValueError, match="alive"):
        dead = State(q=state.q, p=state.p, alive=np.array([[True] * 4 + [False], [True] * 5]))
        simulate_fused(dead, params, Stationary(), t_final=1.0)
    with pytest.raises(ValueError, match="batch size"):
        simulate_fused(state, varied_params(3), Stationary(), t_final=1.0)
    with pytest.raises(ValueError, match="integrator"):
        simulate_fused(state, params, Stationary(), t_final=1.0, integrator="rk4")
    with pytest.raises(ValueError, match="leader dimension"):
        simulate_fused(state, params, Stationary(np.zeros(3)), t_final=1.0)
    with pytest.raises(ValueError, match="record_every"):
        simulate_fused(state, params, Stationary(), t_final=1.0, record_every=0)
    with pytest.raises(TypeError):
        simulate_fused(state, params, Stationary(), t_final=1.0, backend="numba")
    for skin in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="verlet_skin must be a finite number >= 0"):
            simulate_fused(state, params, Stationary(), t_final=1.0, verlet_skin=skin)
    with pytest.raises(ValueError, match="numba"):
        default_terms("gpu")


def test_fused_rejects_a_formation_of_another_batch_size():
    state = State.random_normal(2, 5, 2, seed=0)
    with pytest.raises(ValueError, match=r"formation must have batch size 2; got 3"):
        simulate_fused(state, varied_params(2), Stationary(), t_final=1.0, formation=Formation.uniform(3, 5.0, 5))


def _spread_state(B: int, N: int, dim: int, seed: int) -> State:
    """Clusters of agents far apart: the side-r grid of the cell list exceeds its cap, so its cells are hashed."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-400.0, 400.0, (B, 10, dim))
    q = centres[:, rng.integers(0, 10, N)] + rng.normal(0.0, 1.5, (B, N, dim))
    return State(q=q, p=rng.normal(0.0, 0.5, (B, N, dim)), alive=np.ones((B, N), dtype=bool))


@pytest.mark.parametrize("dim", [2, 3])
def test_fused_cell_loop_on_hashed_buckets_equals_reference(dim):
    from flockform.terms.cells import build_cells, default_max_cells

    B, N = 2, 260
    params = varied_params(B)
    state = _spread_state(B, N, dim, seed=11 + dim)
    formation = Formation(d_L=np.full(B, 6.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.3]))
    assert build_cells(state.q[0], state.alive[0], 1.0, default_max_cells(N))[-1]  # hashed
    leader = StationaryThenConstant(np.zeros(dim), np.full(dim, 0.3), t0=0.3)
    kw = dict(t_final=1.0, integrator="semi-implicit", formation=formation, record_every=2)
    ref = simulate(state, params, leader, **kw)
    got = simulate_fused(state, params, leader, pair_search="cells", **kw)
    assert np.abs(ref.p[-1] - ref.p[0]).max() > 0.1
    np.testing.assert_allclose(got.q, ref.q, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.p, ref.p, rtol=0, atol=TOL)


def test_fused_cell_loop_freezes_a_diverging_member_like_the_reference():
    B, N = 2, 250
    params = varied_params(B)
    state = State.random_normal(B, N, 2, std=4.0, seed=2)
    p = state.p.copy()
    p[1, 7] = 4e13  # member 1: agents 7, 100 and their neighbours (through the α damping) leave the finite range at step 1
    p[1, 100] = -3e13
    state = State(q=state.q, p=p, alive=state.alive)
    formation = Formation(d_L=np.full(B, 5.0), n_agents=np.full(B, N), fixed_spacing=np.array([1.0, 1.2]))
    kw = dict(t_final=1.0, integrator="euler", formation=formation, record_every=1)
    ref = simulate(state, params, Stationary(np.zeros(2)), **kw)
    got = simulate_fused(state, params, Stationary(np.zeros(2)), pair_search="cells", **kw)
    diverged = [e for e in ref.events if e["kind"] == "diverged"]
    assert [e["batch"] for e in diverged] == [1] and diverged[0]["time_s"] == pytest.approx(0.1)
    assert diverged[0]["agent"] not in (7, 100)  # the lowest bad index: a neighbour, whatever its row in cell order
    assert [(e["batch"], e["agent"], e["time_s"]) for e in got.events] == [(e["batch"], e["agent"], e["time_s"]) for e in diverged]
    np.testing.assert_allclose(got.q[:6], ref.q[:6], rtol=0, atol=TOL)  # dense swarm: round-off grows, compare 5 steps
    np.testing.assert_array_equal(got.q[-1, 1], got.q[-2, 1])  # frozen
    np.testing.assert_array_equal(ref.q[-1, 1], ref.q[-2, 1])


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
@pytest.mark.parametrize("dim", [2, 3])
def test_cell_loop_over_members_equals_one_member_at_a_time(dim, integrator):
    """A batch below PARALLEL_MIN_N spreads its members over the threads: each member's numbers are its single run's, bit for bit."""
    from dataclasses import fields

    from flockform.law import LAWS, LawOptions

    B, N = 3, 60
    params = varied_params(B)
    state = State.random_normal(B, N, dim, std=3.0, seed=dim)
    leader = StationaryThenConstant(np.zeros(dim), np.full(dim, 0.4), t0=0.5)
    formation = Formation(d_L=np.full(B, 5.0), n_agents=np.full(B, N))
    law = LAWS["robust"] if integrator == "euler" else LawOptions()
    kw = dict(t_final=2.0, integrator=integrator, record_every=3, pair_search="cells", law=law, closest_pair_after=0.5)
    closest = np.empty(B)
    batch = simulate_fused(state, params, leader, formation=formation, closest_pair_out=closest, **kw)
    for b in range(B):
        one = np.empty(1)
        single = simulate_fused(
            State(q=state.q[b : b + 1], p=state.p[b : b + 1], alive=state.alive[b : b + 1]), type(params)(**{f.name: getattr(params, f.name)[b : b + 1] for f in fields(params)}), leader,
            formation=Formation(d_L=np.full(1, 5.0), n_agents=np.full(1, N)), closest_pair_out=one, **kw,
        )
        np.testing.assert_array_equal(batch.q[:, b], single.q[:, 0])
        np.testing.assert_array_equal(batch.p[:, b], single.p[:, 0])
        assert closest[b] == one[0]


def test_members_are_claimed_once_each_through_the_atomic_counter():
    """Every worker of the fused loops claims members from one counter: each index 0..K−1 exactly once."""
    import numba
    from numba import njit, prange

    from flockform.engine.fused import _fetch_and_increment

    @njit(parallel=True)
    def claim_all(n_workers, n_items):
        counter = np.zeros(1, dtype=np.int64)
        owner = np.full(n_items, -1, dtype=np.int64)
        hits = np.zeros(n_items, dtype=np.int64)
        for w in prange(n_workers):
            while True:
                b = _fetch_and_increment(counter)
                if b >= n_items:
                    break
                owner[b] = w
                hits[b] += 1
        return owner, hits

    n_items = 20000
    n_workers = max(2, numba.get_num_threads())
    owner, hits = claim_all(n_workers, n_items)
    np.testing.assert_array_equal(hits, np.ones(n_items, dtype=np.int64))
    assert owner.min() >= 0 and owner.max() < n_workers
