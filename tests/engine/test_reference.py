"""The engine: eq. 3–4 integration, batching, dimensions, determinism."""

import numpy as np
import pytest

import flockform as ff
from flockform import potentials as P
from flockform.terms.control import AlphaTerm, GammaTerm, StepContext
from flockform.pairs import DensePairs, KDTreePairs, make_backend


def _ctx(q, p, params, d_L=5.0, n=None, sensed=None, t=0.0, q_r=None):
    B, N, D = q.shape
    sensed = np.ones((B, N), bool) if sensed is None else sensed
    q_r = np.zeros((B, D)) if q_r is None else q_r
    form = ff.Formation.uniform(B, d_L, N if n is None else n)
    return StepContext(q=q, p=p, sensed=sensed, active=sensed, t=t, q_r=q_r, p_r=np.zeros((B, D)), params=params, formation=form)


def _total_alpha_potential(q, params, d, b=0):
    eps, h, a, bb, kappa = (float(getattr(params, k)[b]) for k in ("eps", "h", "a", "b", "kappa"))
    d_a, r_a = P.sigma_norm_scalar(d, eps), P.sigma_norm_scalar(kappa * d, eps)
    i, j = np.triu_indices(q.shape[0], 1)
    z = P.sigma_norm(q[j] - q[i], eps)
    return np.sum(P.psi_alpha(z, d_a, r_a, a, bb, h))


@pytest.mark.parametrize("dim", [2, 3])
def test_alpha_gradient_term_is_minus_gradient_of_eq7_potential(dim):
    """With p = 0, the α term is −c1α ∇_{q_i} Σ_{j<k} ψ_α(‖q_k − q_j‖_σ) (eq. 4, eq. 7)."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-4, 4, size=(1, 7, dim))
    params = ff.BatchParams.from_params(ff.ControllerParams(shape=ff.ShapeParams(a=2, b=5, h=0.3)))
    ctx = _ctx(q, np.zeros_like(q), params, n=7)
    d = float(ctx.formation.spacing[0])
    u = AlphaTerm()(ctx)[0]
    e = 1e-6
    grad = np.zeros_like(q[0])
    for i in range(q.shape[1]):
        for k in range(dim):
            qp, qm = q[0].copy(), q[0].copy()
            qp[i, k] += e
            qm[i, k] -= e
            grad[i, k] = (_total_alpha_potential(qp, params, d) - _total_alpha_potential(qm, params, d)) / (2 * e)
    assert np.allclose(u, -params.c1_alpha[0] * grad, atol=1e-5)


def test_gamma_gradient_term_is_minus_gradient_of_leader_potential():
    rng = np.random.default_rng(4)
    q = rng.uniform(-9, 9, size=(1, 5, 2))
    q_r = np.array([[0.5, -1.0]])
    params = ff.BatchParams.from_params(ff.ControllerParams(shape=ff.ShapeParams(a_L=1, b_L=4, a_sigma_L=2.0)))
    u = GammaTerm()(_ctx(q, np.zeros_like(q), params, q_r=q_r))[0]
    eps_L = 0.1
    dl = P.sigma_norm_scalar(5.0, eps_L)

    def V(x):
        return np.sum(P.psi_alpha_L(P.sigma_norm(x - q_r[0], eps_L), dl, 1.0, 4.0, 2.0))

    e = 1e-6
    grad = np.zeros_like(q[0])
    for i in range(5):
        for k in range(2):
            qp, qm = q[0].copy(), q[0].copy()
            qp[i, k] += e
            qm[i, k] -= e
            grad[i, k] = (V(qp) - V(qm)) / (2 * e)
    assert np.allclose(u, -params.c1_gamma[0] * grad, atol=1e-5)


def test_gamma_term_attracts_far_and_repels_near_agents():
    q = np.array([[[10.0, 0.0], [2.0, 0.0], [5.0, 0.0]]])
    params = ff.BatchParams.from_params(ff.ControllerParams())
    u = GammaTerm()(_ctx(q, np.zeros_like(q), params))[0]
    assert u[0, 0] < 0 and u[1, 0] > 0 and abs(u[2, 0]) < 1e-12


def test_consensus_term():
    q = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    p = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    params = ff.BatchParams.from_params(ff.ControllerParams())
    ctx = _ctx(q, p, params, d_L=5.0, n=2)
    u = AlphaTerm()(ctx)[0] - AlphaTerm()(_ctx(q, np.zeros_like(p), params, d_L=5.0, n=2))[0]
    # velocity part is c2α a_ij (p_j − p_i) with a_ij = 1 (close pair, ρ_h = 1)
    assert np.allclose(u, params.c2_alpha[0] * np.array([[-1.0, 0.0], [1.0, 0.0]]))


@pytest.mark.parametrize("dim", [2, 3])
def test_kdtree_backend_equals_dense(dim):
    rng = np.random.default_rng(5)
    q = rng.normal(0, 4, size=(3, 40, dim))
    p = rng.normal(0, 1, size=(3, 40, dim))
    params = ff.BatchParams.from_params([ff.ControllerParams(gains=ff.Gains(c1_alpha=1.0 + k)) for k in range(3)])
    sensed = rng.uniform(size=(3, 40)) > 0.2
    ctx = _ctx(q, p, params, n=12, sensed=sensed)
    ud = AlphaTerm(DensePairs())(ctx)
    uk = AlphaTerm(KDTreePairs())(ctx)
    assert np.allclose(ud, uk, atol=1e-12, rtol=1e-12)


def test_unknown_backend():
    with pytest.raises(ValueError, match="dense"):
        make_backend("gpu")


def _run(B, seeds, dim=2, t_final=6.0, **kw):
    bp = ff.BatchParams.from_params([ff.ControllerParams(gains=ff.Gains(c1_alpha=6.0 + s)) for s in seeds])
    q = np.stack([np.random.default_rng(s).normal(0, 10, size=(8, dim)) for s in seeds])
    leader = ff.StationaryThenConstant(np.zeros(dim), np.full(dim, 0.3), t0=2.0)
    fs = ff.FailureSchedule(np.stack([np.r_[np.full(7, np.inf), 1.0 + s] for s in seeds]))
    return ff.simulate(ff.State.at_rest(q), bp, leader, t_final=t_final, failures=fs, **kw)


@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
def test_batch_equals_single_runs_bit_for_bit(integrator):
    seeds = [0, 1, 2, 3]
    batch = _run(4, seeds, integrator=integrator)
    for b, s in enumerate(seeds):
        single = _run(1, [s], integrator=integrator)
        assert np.array_equal(batch.q[:, b], single.q[:, 0])
        assert np.array_equal(batch.p[:, b], single.p[:, 0])
        assert np.array_equal(batch.alive[:, b], single.alive[:, 0])


@pytest.mark.parametrize("dim", [2, 3])
def test_runs_in_2d_and_3d_and_converges_to_ring(dim):
    bp = ff.BatchParams.from_params(ff.ControllerParams(), batch=2)
    s0 = ff.State.random_normal(2, 6, dim=dim, std=10, seed=11)
    traj = ff.simulate(s0, bp, ff.Stationary(np.zeros(dim)), t_final=40, integrator="semi-implicit", record_every=10)
    assert traj.q.shape == (41, 2, 6, dim)
    dist = np.linalg.norm(traj.q[-1], axis=-1)
    assert np.allclose(dist, 5.0, atol=0.05)


def test_deterministic():
    a = _run(2, [5, 6])
    b = _run(2, [5, 6])
    assert np.array_equal(a.q, b.q)


def test_euler_and_semi_implicit_update_rules():
    """One step from rest-free state: Euler moves q with the old p, semi-implicit with the new."""
    bp = ff.BatchParams.from_params(ff.ControllerParams())
    q0 = np.array([[[9.0, 0.0], [0.0, 9.0], [-9.0, 0.0]]])
    p0 = np.array([[[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]]])
    s0 = ff.State(q0, p0, np.ones((1, 3), bool))
    u = sum(term(_ctx(q0, p0, bp, n=3)) for term in ff.default_terms())
    e = ff.simulate(s0, bp, ff.Stationary(), t_final=0.1, integrator="euler")
    si = ff.simulate(s0, bp, ff.Stationary(), t_final=0.1, integrator="semi-implicit")
    assert np.allclose(e.q[1], q0 + 0.1 * p0)
    assert np.allclose(e.p[1], p0 + 0.1 * u)
    assert np.allclose(si.p[1], p0 + 0.1 * u)
    assert np.allclose(si.q[1], q0 + 0.1 * (p0 + 0.1 * u))


def test_recorder_stride_keeps_first_and_last():
    traj = _run(1, [0], t_final=1.0, record_every=4)
    assert np.allclose(traj.t, [0.0, 0.4, 0.8, 1.0])
    assert traj.q.shape[0] == 4


def test_simulate_rejects_bad_arguments():
    bp = ff.BatchParams.from_params(ff.ControllerParams())
    s0 = ff.State.random_normal(1, 4)
    leader = ff.Stationary()
    with pytest.raises(ValueError, match="dt"):
        ff.simulate(s0, bp, leader, t_final=1, dt=-0.1)
    with pytest.raises(ValueError, match="t_final"):
        ff.simulate(s0, bp, leader, t_final=-1)
    with pytest.raises(ValueError, match="integrator"):
        ff.simulate(s0, bp, leader, t_final=1, integrator="rk4")
    with pytest.raises(ValueError, match="record_every"):
        ff.simulate(s0, bp, leader, t_final=1, record_every=0)
    with pytest.raises(ValueError, match="batch size"):
        ff.simulate(s0, ff.BatchParams.from_params(ff.ControllerParams(), batch=2), leader, t_final=1)
    with pytest.raises(ValueError, match="dimension"):
        ff.simulate(s0, bp, ff.Stationary(np.zeros(3)), t_final=1)
    with pytest.raises(TypeError, match="BatchParams"):
        ff.simulate(s0, ff.ControllerParams(), leader, t_final=1)
    with pytest.raises(TypeError):
        ff.simulate(s0, bp, leader, t_final=1, dtt=0.1)
    with pytest.raises(ValueError, match="initial.t must be 0"):
        ff.simulate(ff.State(s0.q, s0.p, s0.alive, t=5.0), bp, leader, t_final=1)


def test_state_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"\(B, N, D\)"):
        ff.State.at_rest(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="D"):
        ff.State.at_rest(np.zeros((1, 3, 4)))
    with pytest.raises(ValueError, match="p must have"):
        ff.State(np.zeros((1, 3, 2)), np.zeros((1, 3, 3)), np.ones((1, 3), bool))
    with pytest.raises(ValueError, match="alive"):
        ff.State(np.zeros((1, 3, 2)), np.zeros((1, 3, 2)), np.ones((1, 4), bool))
    with pytest.raises(ValueError, match="finite"):
        ff.State.at_rest(np.full((1, 3, 2), np.nan))


def test_a_formation_of_another_batch_size_is_rejected():
    bp = ff.BatchParams.from_params(ff.ControllerParams())
    s0 = ff.State.random_normal(1, 4)
    with pytest.raises(ValueError, match=r"formation must have batch size 1; got 2"):
        ff.simulate(s0, bp, ff.Stationary(), t_final=1, formation=ff.Formation.uniform(2, 5.0, 4))
