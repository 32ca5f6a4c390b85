"""Failures (Assumption 3): schedules, detection delay, eq. 8 update, modes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flockform as ff
from flockform.supervisors.failures import random_failure_times


@settings(max_examples=60)
@given(n=st.integers(3, 30), seed=st.integers(0, 10_000), data=st.data())
def test_random_failures_leave_at_least_three(n, seed, data):
    k = data.draw(st.integers(0, n - 3))
    sep = data.draw(st.floats(0, 5))
    times = random_failure_times(n, k, (10.0, 10.0 + 5.0 * max(k, 1) + 1.0), np.random.default_rng(seed), min_separation=sep)
    finite = np.sort(times[np.isfinite(times)])
    assert finite.size == k
    assert np.sum(~np.isfinite(times)) >= 3
    assert np.all((finite >= 10.0) & (finite <= 11.0 + 5.0 * max(k, 1)))
    assert np.all(np.diff(finite) >= sep - 1e-9)


def test_random_failures_reject_too_many():
    with pytest.raises(ValueError, match="leave at least 3"):
        random_failure_times(8, 6, (0, 10), np.random.default_rng(0))
    with pytest.raises(ValueError, match="min_separation"):
        random_failure_times(8, 5, (0, 10), np.random.default_rng(0), min_separation=5)
    with pytest.raises(ValueError, match="window"):
        random_failure_times(8, 1, (5, 1), np.random.default_rng(0))


def test_schedule_validation():
    with pytest.raises(ValueError, match="at least 2"):
        ff.FailureSchedule(np.array([[1.0, 2.0, np.inf]]))
    with pytest.raises(ValueError, match="mode"):
        ff.FailureSchedule(np.full((1, 3), np.inf), mode="vanished")
    with pytest.raises(ValueError, match="detection_delay"):
        ff.FailureSchedule(np.full((1, 3), np.inf), detection_delay=-1)
    with pytest.raises(ValueError, match="twice"):
        ff.FailureSchedule.from_events([(1.0, 0), (2.0, 0)], 1, 5)
    with pytest.raises(ValueError, match="agent index"):
        ff.FailureSchedule.from_events([(1.0, 9)], 1, 5)


def test_seeded_random_schedule_is_deterministic():
    a = ff.FailureSchedule.random(3, 8, 5, (20, 100), seed=7, min_separation=10)
    b = ff.FailureSchedule.random(3, 8, 5, (20, 100), seed=7, min_separation=10)
    assert np.array_equal(a.fail_time, b.fail_time)
    assert not np.array_equal(a.fail_time[0], a.fail_time[1])


def test_a_seed_sequence_argument_gives_the_same_draws_on_every_call():
    ss = np.random.SeedSequence(7)
    a = ff.FailureSchedule.random(3, 8, 5, (20, 100), seed=ss, min_separation=10)
    b = ff.FailureSchedule.random(3, 8, 5, (20, 100), seed=ss, min_separation=10)
    assert np.array_equal(a.fail_time, b.fail_time)
    assert np.array_equal(a.fail_time, ff.FailureSchedule.random(3, 8, 5, (20, 100), seed=7, min_separation=10).fail_time)
    q1 = ff.State.random_normal(2, 4, seed=ss).q
    q2 = ff.State.random_normal(2, 4, seed=ss).q
    assert np.array_equal(q1, q2)
    assert np.array_equal(q1, ff.State.random_normal(2, 4, seed=7).q)
    # member b is the single run seeded with the b-th child of SeedSequence(seed)
    child = np.random.SeedSequence(7).spawn(2)[1]
    assert np.array_equal(q1[1], np.random.default_rng(child).normal(0.0, 10.0, size=(4, 2)))


def _run(mode, delay=0.0, t_final=8.0):
    bp = ff.BatchParams.from_params(ff.ControllerParams())
    s0 = ff.State.random_normal(1, 6, std=8, seed=2)
    fs = ff.FailureSchedule.from_events([(2.0, 1), (4.0, 3)], 1, 6, detection_delay=delay, mode=mode)
    return ff.simulate(s0, bp, ff.Stationary(), t_final=t_final, failures=fs)


def test_failed_agent_stops_and_shapes_never_change():
    traj = _run("removed")
    k = int(round(2.0 / 0.1))
    assert traj.q.shape[2] == 6 and traj.alive.shape == (traj.t.size, 1, 6)
    assert traj.alive[k - 1, 0, 1] and not traj.alive[k, 0, 1]
    assert np.all(traj.p[k:, 0, 1] == 0.0)
    assert np.all(traj.q[k:, 0, 1] == traj.q[k, 0, 1])


def test_detection_delay_updates_eq8_and_range():
    traj = _run("removed", delay=0.5)
    t = traj.t
    n = traj.n_agents[:, 0]
    assert np.all(n[t < 2.5 - 1e-9] == 6)
    assert np.all(n[(t >= 2.5 - 1e-9) & (t < 4.5 - 1e-9)] == 5)
    assert np.all(n[t >= 4.5 - 1e-9] == 4)
    assert np.allclose(traj.spacing[:, 0], ff.polygon_spacing(n, 5.0))
    kinds = [e["kind"] for e in traj.events]
    assert kinds.count("fail") == 2 and kinds.count("detect") == 2


def test_removed_agent_is_not_sensed_but_frozen_one_is():
    """An agent inside another's range repels it in frozen mode only."""
    bp = ff.BatchParams.from_params(ff.ControllerParams())
    q = np.array([[[5.0, 0.0], [5.5, 0.0], [-5.0, 0.0], [0.0, 5.0]]])
    out = {}
    for mode in ("removed", "frozen"):
        fs = ff.FailureSchedule.from_events([(0.0, 1)], 1, 4, mode=mode)
        traj = ff.simulate(ff.State.at_rest(q), bp, ff.Stationary(), t_final=0.2, failures=fs)
        out[mode] = traj.q[-1, 0, 0]
    # agent 0 sits 0.5 from the failed agent at x = 5.5: only a sensed (frozen) one repels it to −x
    assert out["frozen"][0] < out["removed"][0] - 1e-3


def test_failure_supervisor_keeps_a_change_of_n_made_by_another_supervisor():
    """Detections lower N by their count only; another supervisor's N (here 10) is kept."""

    def set_n_at_one_second(t, state, formation):
        if abs(t - 1.0) < 1e-9:
            return state, formation.with_changes(n_agents=np.full(1, 10)), []
        return state, formation, []

    bp = ff.BatchParams.from_params(ff.ControllerParams())
    s0 = ff.State.random_normal(1, 6, std=8, seed=2)
    fs = ff.FailureSchedule.from_events([(2.0, 1)], 1, 6)
    traj = ff.simulate(s0, bp, ff.Stationary(), t_final=3.0, failures=fs, supervisors=[set_n_at_one_second])
    n = traj.n_agents[:, 0]
    t = traj.t
    assert np.all(n[t < 1.0 - 1e-9] == 6)
    assert np.all(n[(t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9)] == 10)
    assert np.all(n[t >= 2.0 - 1e-9] == 9)
