"""Piecewise (eq. 9) and switching (eq. 10) leader action functions."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from flockform.terms.rings import (
    PiecewiseAction,
    SwitchingAction,
    active_ring_count,
    phi_alpha_L_piecewise,
    phi_alpha_L_switching,
    psi_alpha_L_piecewise,
)
from flockform.potentials import phi_L, sigma_norm_scalar

EPS_L = 0.1
# Table 3 triangle: d = 8.6603, radii and the eq. 12 cut-offs computed here from the paper's numbers
D = 8.6603
RADII = np.array([5.0, 15.3696, 24.9362, 35.9237])
COUNTS = np.array([3, 11, 18, 26])
CUTOFFS = RADII[:-1] * np.cos(np.pi / COUNTS[:-1]) + np.sqrt(3) / 2 * D - 1.5
AMP = np.array([1.0, 1.5, 3.0])
D_AL = sigma_norm_scalar(RADII, EPS_L)
R_AL = sigma_norm_scalar(CUTOFFS, EPS_L)


def f(z, **kw):
    args = dict(d_alpha_L=D_AL, r_alpha_L=R_AL, amplitudes=AMP, a_L=3.0, b_L=3.0, a_sigma_L=1.0, h_L=0.2) | kw
    return phi_alpha_L_piecewise(np.asarray(z, dtype=float), **args)


@pytest.mark.parametrize("sigmoid", ["phi_L", "phi"])
def test_zero_at_every_ring_radius(sigmoid):
    np.testing.assert_allclose(f(D_AL, sigmoid=sigmoid), 0.0, atol=1e-12)


@pytest.mark.parametrize("sigmoid", ["phi_L", "phi"])
def test_each_inner_piece_vanishes_at_its_cutoff_and_jumps_to_repulsion_after(sigmoid):
    left = f(R_AL - 1e-9, sigmoid=sigmoid)
    at = f(R_AL, sigmoid=sigmoid)
    right = f(R_AL + 1e-9, sigmoid=sigmoid)
    np.testing.assert_allclose(left, 0.0, atol=1e-6)  # ρ_h(1) = 0: continuous from the left
    np.testing.assert_allclose(at, 0.0, atol=1e-12)  # "if z ≤ r_αLi" includes the cut-off
    assert np.all(right < -1e-2)  # the next ring's piece repels: the extra agent moves out


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 200.0), st.sampled_from(["phi_L", "phi"]))
def test_continuous_inside_every_piece(z, sigmoid):
    # away from the cut-offs a step of 1e-7 changes φ_αL by at most L·1e-7
    assume(np.min(np.abs(z - R_AL)) >= 1e-5)
    h = 1e-7
    assert abs(f(z + h, sigmoid=sigmoid) - f(z, sigmoid=sigmoid)) < 20 * h


def test_discontinuities_sit_exactly_at_the_eq12_cutoffs():
    # scan Euclidean leader distances; jumps appear at r_Li = d_Li cos(π/N_i) + (√3/2) d − d_ε
    dist = np.linspace(0.0, 60.0, 600_001)
    vals = f(sigma_norm_scalar(dist, EPS_L))
    jumps = dist[1:][np.abs(np.diff(vals)) > 1e-2]
    np.testing.assert_allclose(jumps, CUTOFFS, atol=2e-4)
    np.testing.assert_allclose(jumps[0], 8.5, atol=2e-4)


def test_last_ring_has_no_cutoff():
    far = sigma_norm_scalar(np.array([60.0, 200.0, 1e4]), EPS_L)
    expected = phi_L(far - D_AL[-1], 3.0, 3.0, D_AL[-1], 1.0)
    np.testing.assert_allclose(f(far), expected)
    assert np.all(f(far) > 0)


def test_amplitudes_scale_the_inner_pieces_only():
    z = np.array([0.5 * (D_AL[1] + R_AL[1]), 0.5 * (D_AL[3] + R_AL[2] + 30)])
    doubled = f(z, amplitudes=2 * AMP)
    np.testing.assert_allclose(doubled[0], 2 * f(z)[0])
    np.testing.assert_allclose(doubled[1], f(z)[1])


def test_potential_derivative_is_the_action():
    z = np.array([3.0, 12.0, 30.0, 45.0, 70.0, 95.0, 130.0])
    h = 1e-5
    deriv = (psi_alpha_L_piecewise(z + h, D_AL, R_AL, AMP, 3.0, 3.0) - psi_alpha_L_piecewise(z - h, D_AL, R_AL, AMP, 3.0, 3.0)) / (2 * h)
    np.testing.assert_allclose(deriv, f(z), atol=1e-6)
    assert psi_alpha_L_piecewise(D_AL[0], D_AL, R_AL, AMP, 3.0, 3.0) == pytest.approx(0.0, abs=1e-12)


def test_switching_schedule_from_table3_sw():
    ts = 110 * 0.1  # SW = 110 steps of dt = 0.1 s (reading 8, docs/readings.md)
    steps = np.array([0, 1, 110, 111, 220, 221, 330, 331, 2000])
    got = [active_ring_count(k * 0.1, 4, ts) for k in steps]
    assert got == [1, 1, 1, 2, 2, 3, 3, 4, 4]


@pytest.mark.parametrize("t, k", [(0.0, 1), (5.0, 1), (11.05, 2), (30.0, 3), (100.0, 4)])
def test_switching_is_eq9_on_the_first_k_rings(t, k):
    z = np.linspace(0.0, 150.0, 1001)
    got = phi_alpha_L_switching(z, t, 11.0, D_AL, R_AL, AMP, 3.0, 3.0)
    expected = phi_alpha_L_piecewise(z, D_AL[:k], R_AL[: k - 1], AMP[: k - 1], 3.0, 3.0)
    np.testing.assert_allclose(got, expected)


def test_first_phase_attracts_everyone_to_ring_1_without_cutoff():
    z = sigma_norm_scalar(np.array([30.0, 100.0]), EPS_L)
    got = phi_alpha_L_switching(z, 1.0, 11.0, D_AL, R_AL, AMP, 3.0, 3.0)
    np.testing.assert_allclose(got, phi_L(z - D_AL[0], 3.0, 3.0, D_AL[0], 1.0))
    assert np.all(got > 0)


class _Ctx:
    """The parts of a StepContext an action reads."""

    def __init__(self, B):
        from flockform.params import BatchParams, ControllerParams

        self.params = BatchParams.from_params(ControllerParams(), batch=B)


def test_action_objects_match_the_pure_functions_with_a_batch_axis():
    rng = np.random.default_rng(0)
    z = rng.uniform(0, 150, size=(3, 7))
    ctx = _Ctx(3)
    pw = PiecewiseAction(radii=RADII, cutoffs=CUTOFFS, amplitudes=AMP)
    np.testing.assert_allclose(pw(z, 0.0, ctx), f(z))
    sw = SwitchingAction(radii=RADII, cutoffs=CUTOFFS, amplitudes=AMP, switch_time=11.0)
    np.testing.assert_allclose(sw(z, 15.0, ctx), phi_alpha_L_piecewise(z, D_AL[:2], R_AL[:1], AMP[:1], 3.0, 3.0))
    assert sw.active_rings(15.0) == 2


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"cutoffs": CUTOFFS[:2]}, "cutoffs"),
        ({"cutoffs": CUTOFFS + 20}, "d_Li < r_Li"),
        ({"amplitudes": [1.0, -1.0, 1.0]}, "amplitudes"),
        ({"radii": RADII[::-1]}, "increase"),
        ({"h_L": 1.0}, "h_L"),
        ({"sigmoid": "tanh"}, "sigmoid"),
    ],
)
def test_action_rejects_bad_geometry(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        PiecewiseAction(**({"radii": RADII, "cutoffs": CUTOFFS, "amplitudes": AMP} | kwargs))


def test_unknown_keyword_raises():
    with pytest.raises(TypeError):
        SwitchingAction(radii=RADII, cutoffs=CUTOFFS, amplitudes=AMP, ts=11.0)
