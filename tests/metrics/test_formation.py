"""Metrics on exact regular polygons and perturbed ones."""

import numpy as np
import pytest

import flockform as ff
from flockform.metrics import formation as M
from flockform.trajectory import Trajectory


def polygon(n, radius=5.0, center=(0.0, 0.0), phase=0.3):
    ang = phase + 2 * np.pi * np.arange(n) / n
    return np.stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)], axis=-1)


def traj_of(frames, alive=None, d_L=5.0, center=(0.0, 0.0)):
    q = np.asarray(frames, dtype=float)[:, None]  # (T, 1, N, 2)
    T, _, N, _ = q.shape
    alive = np.ones((T, 1, N), bool) if alive is None else alive
    n_alive = alive.sum(-1)
    return Trajectory(
        t=np.arange(T) * 1.0,
        q=q,
        p=np.zeros_like(q),
        alive=alive,
        leader_q=np.tile(center, (T, 1)),
        leader_p=np.zeros((T, 2)),
        d_L=np.full((T, 1), d_L),
        spacing=ff.polygon_spacing(n_alive, d_L),
        n_agents=n_alive,
        params=ff.BatchParams.from_params(ff.ControllerParams()),
        dt=1.0,
        stride=1,
    )


@pytest.mark.parametrize("n", [3, 5, 8, 31])
@pytest.mark.parametrize("rule", ["shortest", "angular"])
def test_regular_polygon_has_eq8_spacing_and_zero_cost(n, rule):
    q = polygon(n, center=(2.0, -1.0))
    adj = M.adjacent_distances(q[None], rule=rule, q_r=np.array([[2.0, -1.0]]))[0]
    assert np.allclose(adj, ff.polygon_spacing(n, 5.0))
    tr = traj_of([q], center=(2.0, -1.0))
    assert M.fitness_eq15(tr, rule=rule)[0] == pytest.approx(0.0, abs=1e-9)
    assert M.formed_mask(tr)[0, 0]


def test_perturbed_polygon_is_not_formed_and_cost_is_exact():
    q = polygon(6)
    q[0] *= 1.1  # 10 % out: radius error 0.5
    tr = traj_of([q])
    assert not M.formed_mask(tr)[0, 0]
    q_r = np.zeros((1, 2))
    # by hand: the six shortest pairs are four untouched sides (5) and the two
    # sides at q0, sqrt(5.5² + 5² − 2·5.5·5·cos 60°) (law of cosines)
    side = np.sqrt(5.5**2 + 5.0**2 - 2 * 5.5 * 5.0 * np.cos(np.pi / 3))
    expected = np.sqrt(2 * (side - 5.0) ** 2 + 0.5**2)
    assert M.fitness_eq15(tr)[0] == pytest.approx(expected)
    lead, spac = M.distance_rmse(tr)
    assert lead[0, 0] == pytest.approx(0.5 / np.sqrt(6))
    assert M.leader_distances(q, q_r[0]).max() == pytest.approx(5.5)


def test_shortest_rule_differs_from_angular_when_not_a_ring():
    q = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 10.0]])
    short = M.adjacent_distances(q[None], rule="shortest")[0]
    assert np.allclose(np.sort(short), [1.0, 1.0, 2.0, 10.0])
    # around a leader at (1, −5) the angular order is (2,0), (1,0), (0,10), (0,0)
    ang = M.adjacent_distances(q[None], rule="angular", q_r=np.array([[1.0, -5.0]]))[0]
    assert np.allclose(np.sort(ang), [1.0, 2.0, 10.0, np.sqrt(101.0)])


def test_failed_agents_excluded_and_nan_padded():
    q = polygon(5)
    q_full = np.vstack([q, [[100.0, 100.0]]])
    alive = np.array([True] * 5 + [False])
    adj = M.adjacent_distances(q_full[None], alive[None], "angular", np.zeros((1, 2)))[0]
    assert np.isnan(adj[-1]) and np.allclose(adj[:5], ff.polygon_spacing(5, 5.0))
    dl = M.leader_distances(q_full, np.zeros(2), alive)
    assert np.isnan(dl[-1])
    tr = traj_of([q_full], alive=alive[None, None])
    assert M.formed_mask(tr)[0, 0]
    assert M.min_inter_agent_distance(tr)[0] == pytest.approx(ff.polygon_spacing(5, 5.0))


def test_fitness_window_sums_frames():
    q_bad = polygon(4) * 1.2
    tr = traj_of([q_bad, polygon(4)])
    final = M.fitness_eq15(tr)[0]
    both = M.fitness_eq15(tr, window=(0.0, 1.0))[0]
    assert final == pytest.approx(0.0, abs=1e-9)
    assert both > 1.0
    with pytest.raises(ValueError, match="no recorded frame"):
        M.fitness_eq15(tr, window=(5.0, 6.0))


def test_time_to_form():
    tr = traj_of([polygon(4) * 1.2, polygon(4) * 1.1, polygon(4)])
    assert M.time_to_form(tr)[0] == 2.0
    assert M.summarize(tr)[0].formed


def test_bad_metric_arguments():
    with pytest.raises(ValueError, match="rule"):
        M.adjacent_distances(polygon(4)[None], rule="nearest")
    with pytest.raises(ValueError, match="q_r"):
        M.adjacent_distances(polygon(4)[None], rule="angular")
    with pytest.raises(ValueError, match="alive"):
        M.leader_distances(polygon(4), np.zeros(2), np.ones(3, bool))
    with pytest.raises(ValueError, match=r"\(\.\.\., N, D\)"):
        M.pairwise_distances(np.zeros(4))


# --- settled: formed, at rest relative to the leader, held for a window -----


def _with_velocity(tr, p):
    from dataclasses import replace

    return replace(tr, p=np.asarray(p, dtype=float))


def test_hold_mask_and_settle_time_by_hand():
    t = np.arange(10) * 1.0
    ok = np.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 1], bool)
    # runs: 1..3 (length 2 s from t=1 to t=3) and 5..9 (4 s)
    held = M.hold_mask(ok, t, 2.0)
    assert held.tolist() == [False, False, False, True, False, False, False, True, True, True]
    assert M.settle_time(ok, t, 2.0) == 5.0
    assert M.settle_time(ok, t, 4.0) == 5.0
    assert np.isnan(M.settle_time(ok, t, 4.5))
    assert M.hold_mask(ok, t, 0.0).tolist() == ok.tolist()
    ok_end_false = ok.copy()
    ok_end_false[-1] = False
    assert np.isnan(M.settle_time(ok_end_false, t, 0.0))


def test_settled_needs_rest_relative_to_the_leader():
    q = polygon(8)
    tr = traj_of([q] * 8)  # 8 frames, 1 s apart, exact polygon, standing still
    tol = M.SettleTolerances(hold_s=5.0)
    assert M.settled_mask(tr, tol)[:, 0].tolist() == [False] * 5 + [True] * 3
    assert M.time_to_settle(tr, tol)[0] == 0.0
    # a formation whose velocity flips sign each frame: formed, never settled
    flip = np.zeros((8, 1, 8, 2))
    flip[..., 0] = 0.5 * (-1.0) ** np.arange(8)[:, None, None]
    moving = _with_velocity(tr, flip)
    assert M.formed_mask(moving)[:, 0].all()
    assert not M.settled_mask(moving, tol).any()
    assert np.isnan(M.time_to_settle(moving, tol)[0])
    # speed 0.04 m/s < 0.01 · d_L = 0.05 m/s counts as at rest; 0.06 does not
    slow = np.zeros((8, 1, 8, 2))
    slow[..., 1] = 0.04
    assert M.settled_mask(_with_velocity(tr, slow), tol)[-1, 0]
    slow[..., 1] = 0.06
    assert not M.settled_mask(_with_velocity(tr, slow), tol)[-1, 0]


def test_time_to_settle_is_the_start_of_the_final_run():
    q = polygon(6)
    bad = q.copy()
    bad[0] *= 1.1
    frames = [bad, q, q, bad, q, q, q, q, q, q]  # formed at 1–2, then from 4 on
    tr = traj_of(frames)
    tol = M.SettleTolerances(hold_s=3.0)
    assert M.time_to_form(tr)[0] == 1.0
    assert M.time_to_settle(tr, tol)[0] == 4.0
    s = M.summarize(tr, tol=tol)[0]
    assert s.formed and s.settled and s.time_to_settle_s == 4.0 and s.time_to_form_s == 1.0


@pytest.mark.parametrize("kw", [{"speed_tol": 0.0}, {"radius_tol": 1.5}, {"hold_s": -1.0}, {"spacing_tol": float("nan")}])
def test_settle_tolerances_reject_bad_values(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        M.SettleTolerances(**kw)
