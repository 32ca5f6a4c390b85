"""The hole-filling rule: which agents it pushes, which way, and the compiled form equals the NumPy one."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.errors import InputError
from flockform.formation import Formation
from flockform.geometry import interaction_range, polygon_spacing
from flockform.law import LawOptions
from flockform.params import BatchParams, ControllerParams
from flockform.terms.control import StepContext
from flockform.terms.holes import HOLE_BAND, HoleFillingTerm, hole_push
from flockform.terms.holes_numba import hole_filling_rows
from flockform.terms.kernels import member_coefficients

D_L = 5.0


def ring(angles_deg, radius=D_L, centre=(0.0, 0.0)):
    a = np.radians(np.asarray(angles_deg, dtype=float))
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=-1)


def ctx_for(q, sensed=None, n_agents=None, q_r=None):
    B, N, _ = q.shape
    sensed = np.ones((B, N), bool) if sensed is None else sensed
    params = BatchParams.from_params([ControllerParams()] * B)
    formation = Formation(d_L=np.full(B, D_L), n_agents=np.full(B, N if n_agents is None else n_agents))
    q_r = np.zeros((B, 2)) if q_r is None else q_r
    return StepContext(q=q, p=np.zeros_like(q), sensed=sensed, active=sensed, t=0.0, q_r=q_r, p_r=np.zeros((B, 2)), params=params, formation=formation)


def test_a_formed_polygon_is_not_pushed():
    for n in (8, 31, 200):
        q = ring(np.arange(n) * 360.0 / n)[None]
        ctx = ctx_for(q)
        assert polygon_spacing(n, D_L) < interaction_range(polygon_spacing(n, D_L), 1.2)
        np.testing.assert_array_equal(HoleFillingTerm(gain=0.005)(ctx), 0.0)


def test_the_agents_beside_a_hole_slide_into_it():
    # 40 places of a 40-gon (gap 9°, d = 0.785, r = 0.942); places 10–13 empty: a hole of 5 gaps
    n = 40
    keep = [k for k in range(n) if k not in (10, 11, 12, 13)]
    q = ring(np.array(keep) * 9.0)[None]
    push = hole_push(q, np.zeros((1, 2)), np.ones((1, len(keep)), bool), np.array([D_L]), interaction_range(np.array([polygon_spacing(n, D_L)]), 1.2))
    expected = np.zeros(len(keep))
    expected[keep.index(9)] = 1.0  # its next agent counter-clockwise is across the hole
    expected[keep.index(14)] = -1.0  # its previous one is
    np.testing.assert_array_equal(push[0], expected)
    u = HoleFillingTerm(gain=0.25)(ctx_for(q, n_agents=n))[0]
    i, j = keep.index(9), keep.index(14)
    t9 = np.array([-np.sin(np.radians(81.0)), np.cos(np.radians(81.0))])  # counter-clockwise tangent at 81°
    np.testing.assert_allclose(u[i], 0.25 * t9, rtol=0, atol=1e-15)
    np.testing.assert_allclose(u[j], 0.25 * np.array([np.sin(np.radians(126.0)), -np.cos(np.radians(126.0))]), rtol=0, atol=1e-15)
    assert np.count_nonzero(np.abs(u).sum(axis=1)) == 2


def test_only_agents_on_the_circle_are_pushed_and_unsensed_agents_are_holes():
    n = 40
    angles = np.arange(n) * 9.0
    r = interaction_range(np.array([polygon_spacing(n, D_L)]), 1.2)
    q = ring(angles)
    q[5] *= 1.0 + 1.5 * HOLE_BAND  # off the circle: not pushed, still a neighbour by angle
    sensed = np.ones(n, bool)
    sensed[20:24] = False  # failed agents leave a hole and are never pushed
    push = hole_push(q[None], np.zeros((1, 2)), sensed[None], np.array([D_L]), r)[0]
    expected = np.zeros(n)
    expected[19], expected[24] = 1.0, -1.0
    np.testing.assert_array_equal(push, expected)
    q[5] = ring([45.0], radius=D_L * (1.0 + 0.5 * HOLE_BAND))[0]  # inside the band
    q[6:9] = ring([55.0, 60.0, 70.0], radius=1.0)  # three agents near the leader: off the circle
    push = hole_push(q[None], np.zeros((1, 2)), np.ones((1, n), bool), np.array([D_L]), r)[0]
    assert push[6:9].tolist() == [0.0, 0.0, 0.0]
    assert push[4] == 0.0  # its next agent by angle is 5, at 45°
    assert push[5] == 1.0 and push[9] == -1.0  # the hole between 45° and 81°


def test_batch_members_are_independent_and_the_leader_is_the_centre():
    rng = np.random.default_rng(3)
    q = np.stack([ring(np.sort(rng.uniform(0, 360, 50))) for _ in range(3)]) + np.array([[[0.0, 0.0]], [[2.0, -1.0]], [[0.0, 0.0]]])
    q_r = np.array([[0.0, 0.0], [2.0, -1.0], [0.0, 0.0]])
    sensed = rng.random((3, 50)) > 0.1
    u = HoleFillingTerm(gain=0.01)(ctx_for(q, sensed=sensed, q_r=q_r))
    for b in range(3):
        one = HoleFillingTerm(gain=0.01)(ctx_for(q[b : b + 1] - q_r[b], sensed=sensed[b : b + 1]))
        np.testing.assert_allclose(u[b], one[0], rtol=0, atol=1e-15)
    assert np.any(u != 0.0)
    rel = q - q_r[:, None]
    np.testing.assert_allclose(np.einsum("bnd,bnd->bn", u, rel), 0.0, atol=1e-15)  # tangential
    assert set(np.round(np.linalg.norm(u, axis=-1), 15).ravel()) <= {0.0, 0.01}


@pytest.mark.parametrize("seed", range(4))
def test_compiled_rows_equal_the_numpy_term_in_any_row_order(seed):
    rng = np.random.default_rng(seed)
    n = 300
    angles = np.sort(rng.uniform(0.0, 360.0, n))
    q = ring(angles, radius=D_L * (1.0 + rng.uniform(-0.03, 0.03, n))) + np.array([0.7, -0.2])
    q_r = np.array([0.7, -0.2])
    params = BatchParams.from_params(ControllerParams())
    formation = Formation(d_L=np.array([D_L]), n_agents=np.array([n]))
    ref = HoleFillingTerm(gain=0.005)(ctx_for(q[None], n_agents=n, q_r=q_r[None]))[0]
    assert np.count_nonzero(np.abs(ref).sum(axis=1)) >= 5
    coeffs = member_coefficients(params, formation.spacing, formation.d_L, LawOptions(hole_filling=0.005))[0]
    perm = rng.permutation(n)
    out = np.zeros((n, 2))
    hole_filling_rows(q[perm], q_r, coeffs, out)
    np.testing.assert_allclose(out, ref[perm], rtol=0, atol=1e-15)


def test_three_dimensional_agents_are_rejected():
    q = np.zeros((1, 4, 3))
    params = BatchParams.from_params(ControllerParams())
    ctx = StepContext(q=q, p=q, sensed=np.ones((1, 4), bool), active=np.ones((1, 4), bool), t=0.0, q_r=np.zeros((1, 3)), p_r=np.zeros((1, 3)), params=params,
                      formation=Formation(d_L=np.array([D_L]), n_agents=np.array([4])))
    with pytest.raises(InputError, match="hole_filling needs 2-D"):
        HoleFillingTerm(gain=0.005)(ctx)
