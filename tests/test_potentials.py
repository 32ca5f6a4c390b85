"""Known properties of the scalar laws (eqs. 5–7)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flockform import potentials as P

pos = st.floats(0.1, 20.0)
unit = st.floats(0.05, 0.95)


@given(a=pos, extra=st.floats(0.0, 20.0))
def test_phi_is_zero_at_zero(a, extra):
    b = a + extra
    assert abs(float(P.phi(0.0, a, b))) < 1e-12


@given(a=pos, extra=st.floats(0.0, 20.0), z=st.floats(-50, 50))
def test_phi_bounded_by_minus_b_and_a(a, extra, z):
    b = a + extra
    v = float(P.phi(z, a, b))
    assert -b - 1e-9 <= v <= a + 1e-9


def test_phi_limits():
    assert P.phi(-1e9, 2.0, 5.0) == pytest.approx(-5.0, abs=1e-6)
    assert P.phi(1e9, 2.0, 5.0) == pytest.approx(2.0, abs=1e-6)


@given(a_L=pos, extra=st.floats(0.0, 20.0), dL=st.floats(0.5, 30), asl=st.floats(0.2, 5))
def test_phi_L_zero_at_zero_and_at_desired_distance(a_L, extra, dL, asl):
    b_L = a_L + extra
    assert abs(float(P.phi_L(0.0, a_L, b_L, dL, asl))) < 1e-12
    assert abs(float(P.phi_alpha_L(dL, dL, a_L, b_L, asl))) < 1e-12


@given(h=unit)
def test_rho_h_continuous_at_breakpoints(h):
    for x in (h, 1.0):
        left = P.rho_h(x - 1e-9, h)
        right = P.rho_h(x + 1e-9, h)
        assert abs(float(left - right)) < 1e-6
    assert float(P.rho_h(0.0, h)) == 1.0
    assert float(P.rho_h(1.0, h)) == pytest.approx(0.0, abs=1e-15)
    assert float(P.rho_h(1.5, h)) == 0.0


@given(h=unit)
def test_rho_h_derivative_continuous(h):
    """ρ_h is C¹: one-sided difference quotients agree at z = h and z = 1."""
    e = 1e-6
    for x in (h, 1.0):
        left = (P.rho_h(x, h) - P.rho_h(x - e, h)) / e
        right = (P.rho_h(x + e, h) - P.rho_h(x, h)) / e
        assert abs(float(left - right)) < 1e-3


@given(h=unit)
def test_rho_h_monotone_in_unit_interval(h):
    z = np.linspace(0, 1.2, 500)
    v = P.rho_h(z, h)
    assert np.all(np.diff(v) <= 1e-15)
    assert np.all((v >= 0) & (v <= 1))


def test_sigma_norm_differentiable_at_zero():
    eps = 0.1
    for d in (2, 3):
        assert np.allclose(P.sigma_gradient(np.zeros(d), eps), 0.0)
        # symmetric difference quotients at 0 vanish, and match the gradient nearby
        for k in range(d):
            e = np.zeros(d)
            e[k] = 1e-6
            fd = (P.sigma_norm(e, eps) - P.sigma_norm(-e, eps)) / 2e-6
            assert abs(float(fd)) < 1e-9
    # the Euclidean norm is not: its one-sided slopes are ±1 — the σ-norm's are ~0
    e = np.array([1e-6, 0.0])
    assert abs(float(P.sigma_norm(e, eps)) / 1e-6) < 1e-5


@settings(max_examples=50)
@given(x=st.lists(st.floats(-30, 30), min_size=3, max_size=3), eps=unit)
def test_sigma_gradient_matches_finite_differences(x, eps):
    z = np.array(x)
    g = P.sigma_gradient(z, eps)
    fd = np.zeros(3)
    e = 1e-6
    for k in range(3):
        dz = np.zeros(3)
        dz[k] = e
        fd[k] = (P.sigma_norm(z + dz, eps) - P.sigma_norm(z - dz, eps)) / (2 * e)
    assert np.allclose(g, fd, atol=1e-6)


def test_sigma_norm_of_length_matches_vector_version():
    z = np.random.default_rng(0).normal(size=(4, 5, 2))
    assert np.allclose(P.sigma_norm(z, 0.3), P.sigma_norm_scalar(np.linalg.norm(z, axis=-1), 0.3))


@pytest.mark.parametrize("a,b,h,eps,d,kappa", [(5, 5, 0.2, 0.1, 3.8, 1.2), (1, 4, 0.5, 0.3, 1.0117, 1.5), (2, 9, 0.9, 0.05, 7.0, 1.9)])
def test_psi_alpha_derivative_is_phi_alpha(a, b, h, eps, d, kappa):
    d_a = P.sigma_norm_scalar(d, eps)
    r_a = P.sigma_norm_scalar(kappa * d, eps)
    z = np.linspace(0.05, 1.3 * r_a, 301)
    e = 1e-5
    fd = (P.psi_alpha(z + e, d_a, r_a, a, b, h) - P.psi_alpha(z - e, d_a, r_a, a, b, h)) / (2 * e)
    assert np.allclose(fd, P.phi_alpha(z, d_a, r_a, a, b, h), atol=1e-6)
    assert float(P.psi_alpha(d_a, d_a, r_a, a, b, h)) == 0.0
    assert np.all(P.psi_alpha(z, d_a, r_a, a, b, h) >= -1e-12)  # minimum at d_α


def test_psi_alpha_is_flat_beyond_cutoff():
    d_a, r_a = P.sigma_norm_scalar(5.0, 0.1), P.sigma_norm_scalar(6.0, 0.1)
    v = P.psi_alpha(np.array([r_a, r_a + 1, r_a + 10]), d_a, r_a, 5, 5, 0.2)
    assert np.allclose(v, v[0], atol=1e-12)


def test_psi_alpha_L_derivative_is_phi_alpha_L():
    dl = P.sigma_norm_scalar(5.0, 0.1)
    z = np.linspace(0.0, 60.0, 400)
    e = 1e-5
    fd = (P.psi_alpha_L(z + e, dl, 2.0, 4.0) - P.psi_alpha_L(z - e, dl, 2.0, 4.0)) / (2 * e)
    assert np.allclose(fd, P.phi_alpha_L(z, dl, 2.0, 4.0), atol=1e-6)
    assert float(P.psi_alpha_L(dl, dl, 2.0, 4.0)) == pytest.approx(0.0, abs=1e-12)


def test_phi_alpha_has_cutoff_at_r():
    """Fig. 1: with d = 5 and κ = 1.2, φ_α vanishes for distances ≥ r = 6."""
    eps = 0.1
    d_a, r_a = P.sigma_norm_scalar(5.0, eps), P.sigma_norm_scalar(6.0, eps)
    dist = np.array([6.0, 6.5, 10.0])
    assert np.all(P.phi_alpha(P.sigma_norm_scalar(dist, eps), d_a, r_a, 5, 5, 0.2) == 0.0)
    assert float(P.phi_alpha(d_a, d_a, r_a, 5, 5, 0.2)) == 0.0
    assert float(P.phi_alpha(P.sigma_norm_scalar(4.0, eps), d_a, r_a, 5, 5, 0.2)) < 0  # repulsion inside d


def test_phi_beta_is_repulsive_with_cutoff():
    z = np.linspace(0, 5, 200)
    v = P.phi_beta(z, 3.0, 0.9)
    assert np.all(v <= 0)
    assert np.all(v[z >= 3.0] == 0)


def test_any_leading_shape():
    z = np.random.default_rng(1).uniform(0, 10, size=(2, 3, 4))
    assert P.phi(z, 1, 2).shape == z.shape
    assert P.rho_h(z, 0.3).shape == z.shape
    assert P.phi_alpha(z, 3, 5, 1, 2, 0.2).shape == z.shape
    assert P.psi_alpha(z, 3.0, 5.0, 1.0, 2.0, 0.2).shape == z.shape
    v = np.random.default_rng(1).normal(size=(2, 3, 4, 2))
    assert P.sigma_norm(v, 0.1).shape == (2, 3, 4)
    assert P.sigma_gradient(v, 0.1).shape == v.shape


def test_bad_inputs_rejected():
    with pytest.raises(ValueError, match="trailing vector axis"):
        P.sigma_norm(1.0, 0.1)
    with pytest.raises(ValueError, match="trailing vector axis"):
        P.sigma_gradient(2.0, 0.1)
    with pytest.raises(ValueError, match=r"h must lie in the open interval \(0, 1\)"):
        P.rho_h(0.5, 1.0)
    with pytest.raises(ValueError, match="0 < a <= b"):
        P.phi(0.0, 3.0, 2.0)
    with pytest.raises(ValueError, match="0 < a_L <= b_L"):
        P.phi_alpha_L(1.0, 5.0, 3.0, 2.0)
    with pytest.raises(ValueError, match="eps must be > 0"):
        P.sigma_norm(np.ones(2), 0.0)
    with pytest.raises(ValueError, match="eps must be > 0"):
        P.sigma_gradient(np.ones(2), -1.0)
    with pytest.raises(ValueError, match="r_alpha must be > 0"):
        P.phi_alpha(1.0, 1.0, 0.0, 1, 1, 0.2)
    with pytest.raises(ValueError, match="d_beta must be > 0"):
        P.phi_beta(1.0, 0.0, 0.9)
    with pytest.raises(ValueError, match="must be a scalar"):
        P.psi_alpha(1.0, np.array([1.0, 2.0]), 3.0, 1, 1, 0.2)
