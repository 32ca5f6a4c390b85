"""The α ring mode of flockform.engine.stability: a closed form against a hand computation and the full Jacobian."""

import math

import numpy as np
import pytest

from flockform.engine.stability import alpha_ring_mode, euler_dt_limit, largest_stable_dt
from flockform.errors import InputError
from flockform.scenario.builtin import get_config
from flockform.scenario.features.rings import ring_jacobians
from flockform.scenario.features.rings_config import robust_ring_overrides


def test_alpha_ring_mode_by_hand_for_the_triangle_spacing():
    # d = 2 sin(π/3) · 5, ε = 0.1, κ = 1.07, h = 0.2, a = b = 5 (σ1'(0) = 1), c1α = 6.6, c2α = 2.4, c_t = 1
    d = 10 * math.sin(math.pi / 3)
    z_d = (math.sqrt(1 + 0.1 * d * d) - 1) / 0.1
    z_r = (math.sqrt(1 + 0.1 * (1.07 * d) ** 2) - 1) / 0.1
    x = (z_d / z_r - 0.2) / 0.8
    a_ij = 0.5 * (1 + math.cos(math.pi * x))
    k = 4 * 6.6 * a_ij * 5.0 * d * d / (1 + 0.1 * d * d)
    c = 1.0 + 4 * 2.4 * a_ij
    assert alpha_ring_mode(6.6, 2.4, 5.0, 5.0, 0.1, 0.2, 1.07, d, 1.0) == pytest.approx((c, k), rel=1e-12)
    assert 0.02 < a_ij < 0.04 and 30 < k < 36  # the ring spacing sits near the end of the bump


def test_alpha_ring_mode_rejects_bad_values():
    with pytest.raises(InputError, match="κ > 1"):
        alpha_ring_mode(6.6, 2.4, 5.0, 5.0, 0.1, 0.2, 1.0, 8.66, 1.0)


def test_the_alpha_mode_bound_is_the_step_limit_of_the_whole_triangle_formation():
    """Old robust ring gains with split damping 3/1: the single-mode limit matches the full formation's largest stable dt."""
    cfg = get_config("multi-circle-triangle", robust_ring_overrides() | {"gains.c2_gamma": 3.0, "model.c2_gamma_tangential": 1.0})
    jq, jp = ring_jacobians(cfg)
    full = largest_stable_dt(jq, jp, "euler", dt_max=0.2, tol=1e-4)
    c, k = alpha_ring_mode(6.6, 2.4, 5.0, 5.0, 0.1, 0.2, 1.07, 10 * math.sin(math.pi / 3), 1.0)
    assert full < 0.1  # dt = 0.1 is unstable with Table 3's c1α
    assert full == pytest.approx(euler_dt_limit(c, k), rel=0.05)
