"""The per-member kernels: the pair-list α sums and the block pair law against the plain loops, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.formation import Formation
from flockform.params import BatchParams, ControllerParams
from flockform.terms.kernels import (
    I_R_SQ,
    SHORT_ROWS,
    _padded,
    _scan_pairs,
    alpha_constants,
    alpha_member,
    alpha_member_listed,
    alpha_pair,
    member_coefficients,
    pair_coefficients,
    verlet_work,
)

_NAMES = ["c1_alpha", "c2_alpha", "a", "b", "eps", "h", "kappa"]
_ROWS = [[8.1, 2.3, 5.0, 5.0, 0.1, 0.2, 1.2], [5.0, 1.1, 2.0, 6.0, 0.3, 0.5, 1.5], [12.0, 4.0, 1.0, 1.5, 0.05, 0.1, 1.1]]


def _coeffs(n: int) -> np.ndarray:
    params = BatchParams.from_params([ControllerParams().with_vector(row, _NAMES) for row in _ROWS])
    form = Formation(d_L=params.d_L, n_agents=np.full(params.batch_size, n))
    return member_coefficients(params, form.spacing, form.d_L)


def _walk(n: int, dim: int, steps: int, step_size: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of ``steps`` states of a random walk of a cloud of n agents, shape (steps, n, dim)."""
    rng = np.random.default_rng(seed)
    q0 = rng.normal(scale=0.6 * np.sqrt(n), size=(n, dim))
    q = q0 + np.cumsum(rng.normal(scale=step_size, size=(steps, n, dim)), axis=0)
    return q, rng.normal(size=(steps, n, dim))


def _listed_and_all_pairs(q: np.ndarray, p: np.ndarray, c: np.ndarray, work: tuple, skin: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The α sums of one state from the pair-list kernel (with ``work``) and from the all-pairs loop, shape (n, dim) each."""
    n, dim = q.shape
    got = np.zeros((n, dim))
    alpha_member_listed(q, p, c, got, skin, work)
    want = np.zeros((n, dim))
    alpha_member(q, p, np.ones(n, dtype=bool), c, want)
    return got, want


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("skin", [0.0, 0.1, 0.5, 2.0])
@pytest.mark.parametrize("step_size", [0.002, 0.05, 0.5])
def test_listed_alpha_sums_equal_the_all_pairs_loop_bit_for_bit(dim, skin, step_size):
    # A moving cloud: the list is reused while agents move less than s/2 and rebuilt otherwise.
    n, steps = 31, 40
    q, p = _walk(n, dim, steps, step_size, seed=dim)
    coeffs = _coeffs(n)
    sensed = np.ones(n, dtype=bool)
    for c in coeffs:
        work = verlet_work(n, dim)
        in_range = 0
        for k in range(steps):
            want = np.zeros((n, dim))
            alpha_member(q[k], p[k], sensed, c, want)
            got = np.zeros((n, dim))
            alpha_member_listed(q[k], p[k], c, got, skin, work)
            np.testing.assert_array_equal(got, want)
            diff = q[k][:, None] - q[k][None]
            in_range += int(np.sum(np.einsum("ijd,ijd->ij", diff, diff) < c[I_R_SQ]) // 2)
        assert in_range > steps  # pairs in range at most steps, so the sums are not trivially zero


def test_listed_alpha_sums_reuse_the_list_and_rebuild_it():
    n, dim = 31, 2
    q, p = _walk(n, dim, 30, 0.002, seed=5)
    c = _coeffs(n)[0]
    work = verlet_work(n, dim)
    info = work[3]
    out = np.zeros((n, dim))
    alpha_member_listed(q[0], p[0], c, out, 0.5, work)
    built = work[2].copy()
    assert info[1] == 1 and 0 < info[0] < n * (n - 1) // 2
    alpha_member_listed(q[1], p[1], c, out, 0.5, work)
    np.testing.assert_array_equal(work[2], built)  # moved less than s/2: the list was reused
    r = np.sqrt(c[I_R_SQ])
    one = q[1].copy()
    one[7, 0] += 0.3 * r  # one agent moves by more than s/2 = 0.25 r, the others hardly: still exact
    np.testing.assert_array_equal(*_listed_and_all_pairs(one, p[1], c, work))
    np.testing.assert_array_equal(work[2], built)  # two largest displacements sum to < s: reused
    two = one.copy()
    two[3, 1] -= 0.3 * r  # two agents by 0.3 r each: 0.6 r > s, rebuilt on the new positions
    alpha_member_listed(two, p[1], c, out, 0.5, work)
    np.testing.assert_array_equal(work[2], two)


def test_listed_alpha_sums_test_every_pair_when_the_list_would_overflow():
    # 200 agents packed within r of each other: every one of the 19900 pairs is within r + s,
    # more than the list holds (64 per agent), so every pair is tested at every step.
    n, dim = 200, 2
    c = _coeffs(n)[0]
    r = np.sqrt(c[I_R_SQ])
    rng = np.random.default_rng(1)
    q = rng.uniform(0, 0.6 * r, size=(n, dim))
    p = rng.normal(size=(n, dim))
    work = verlet_work(n, dim)
    np.testing.assert_array_equal(*_listed_and_all_pairs(q, p, c, work))
    assert work[3][1] == 0 and work[3][0] > work[0].shape[0] - 1


def test_listed_alpha_sums_spread_non_finite_values_as_the_all_pairs_loop():
    n, dim = 12, 2
    q, p = _walk(n, dim, 2, 0.01, seed=2)
    c = _coeffs(n)[0]
    work = verlet_work(n, dim)
    alpha_member_listed(q[0], p[0], c, np.zeros((n, dim)), 0.5, work)
    bad = q[1].copy()
    bad[3, 0] = np.nan
    with np.errstate(all="ignore"):
        got, want = _listed_and_all_pairs(bad, p[1], c, work)
    np.testing.assert_array_equal(got, want)
    assert np.isnan(got).any() and work[3][1] == 0


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("n", [1, 2, 15, 16, 17, 63, 64, 65, 130])
def test_rebuild_scan_lists_every_pair_within_range_in_row_order(n, dim):
    # Rows are scanned 64 agents at a time over coordinates padded to 16: n around both sizes.
    rng = np.random.default_rng(n + 100 * dim)
    q = rng.normal(scale=2.0, size=(n, dim))
    list_sq = 3.0
    i, j = np.triu_indices(n, k=1)
    d = q[j] - q[i]
    sq = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    if dim == 3:
        sq = sq + d[:, 2] * d[:, 2]
    want = sq < list_sq
    cap = i.size
    li = np.full(cap + 1, -1, dtype=np.int64)
    lj = np.full(cap + 1, -1, dtype=np.int64)
    nl = _scan_pairs(q, list_sq, np.zeros((3, _padded(n))), li, lj, cap)
    assert nl == int(want.sum())
    np.testing.assert_array_equal(li[:nl], i[want])
    np.testing.assert_array_equal(lj[:nl], j[want])
    if n >= 15:
        assert 0 < nl < cap  # some pairs in range and some not


@pytest.mark.parametrize("dim", [2, 3])
def test_rebuild_scan_counts_past_its_capacity_without_writing_there(dim):
    n = 40
    q = np.zeros((n, dim))  # every pair at distance 0
    cap = 100
    li = np.full(cap + 1, -1, dtype=np.int64)
    lj = np.full(cap + 1, -1, dtype=np.int64)
    assert _scan_pairs(q, 1.0, np.zeros((3, _padded(n))), li, lj, cap) == n * (n - 1) // 2
    i, j = np.triu_indices(n, k=1)
    np.testing.assert_array_equal(li[:cap], i[:cap])
    np.testing.assert_array_equal(lj[:cap], j[:cap])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("spread", [0.15, 0.6, 3.0])
def test_listed_alpha_sums_add_short_and_long_rows_as_the_all_pairs_loop(dim, spread):
    # From a packed cloud (every row long: kept in registers) to a sparse one (about one pair per
    # agent: added in place); both ways must give the all-pairs loop's sums bit for bit.
    n = 40
    c = _coeffs(n)[0]
    r = np.sqrt(c[I_R_SQ])
    rng = np.random.default_rng(int(spread * 100) + dim)
    q = rng.normal(scale=spread * r * np.sqrt(n) / 4.0, size=(n, dim))
    p = rng.normal(size=(n, dim))
    work = verlet_work(n, dim)
    got, want = _listed_and_all_pairs(q, p, c, work)
    np.testing.assert_array_equal(got, want)
    listed = int(work[3][0])
    assert listed > 0 and np.abs(want).max() > 0.0
    if spread == 0.15:
        assert listed >= SHORT_ROWS * n  # long rows
    if spread == 3.0:
        assert listed < SHORT_ROWS * n  # short rows


def test_listed_alpha_sums_fall_back_on_an_infinite_position():
    n, dim = 12, 2
    q, p = _walk(n, dim, 1, 0.01, seed=3)
    c = _coeffs(n)[0]
    bad = q[0].copy()
    bad[5, 1] = np.inf
    work = verlet_work(n, dim)
    with np.errstate(all="ignore"):
        got, want = _listed_and_all_pairs(bad, p[0], c, work)
    np.testing.assert_array_equal(got, want)
    assert work[3][1] == 0


@pytest.mark.parametrize("robust", [False, True])
def test_block_pair_law_equals_the_one_pair_law_bit_for_bit(robust):
    c = _coeffs(31)[1].copy()
    if robust:
        c[26] = 0.8  # I_REP_G: the robust law's unit-vector repulsion
    k = alpha_constants(c)
    sq = np.linspace(0.0, c[I_R_SQ], 997)
    cq = np.empty_like(sq)
    cp = np.empty_like(sq)
    pair_coefficients(sq, sq.shape[0], k, cq, cp)
    want = np.array([alpha_pair(s, k) for s in sq])
    np.testing.assert_array_equal(cq, want[:, 0])
    np.testing.assert_array_equal(cp, want[:, 1])
