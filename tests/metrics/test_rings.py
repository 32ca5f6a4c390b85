"""Ring-aware metrics: membership, per-ring angular adjacency, completeness."""

import numpy as np
import pytest

from flockform.params import BatchParams, ControllerParams
from flockform.metrics.rings import assign_rings, relative_speed, ring_adjacent_distances, ring_metrics
from flockform.rings import plan_rings
from flockform.trajectory import Trajectory

PLAN = plan_rings(3, 5.0, counts=[11, 18, 26], kappa=1.07, d_eps=1.5)


def _on_rings(rng, plan, leader=(0.0, 0.0)):
    """Agents exactly on their rings as regular polygons, each ring randomly rotated; shape (N, 2)."""
    pts = []
    for n, r in zip(plan.counts, plan.radii):
        a = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(n) / n
        pts.append(np.stack([r * np.cos(a), r * np.sin(a)], axis=-1))
    q = np.concatenate(pts) + np.asarray(leader)
    return q[rng.permutation(len(q))]


def _trajectory(frames, leader):
    q = np.asarray(frames, dtype=float)  # (T, B, N, 2)
    T, B, N, _ = q.shape
    lq = np.broadcast_to(np.asarray(leader, dtype=float), (T, 2)).copy()
    return Trajectory(
        t=np.arange(T, dtype=float),
        q=q,
        p=np.zeros_like(q),
        alive=np.ones((T, B, N), dtype=bool),
        leader_q=lq,
        leader_p=np.zeros_like(lq),
        d_L=np.full((T, B), 5.0),
        spacing=np.full((T, B), PLAN.spacing),
        n_agents=np.full((T, B), N),
        params=BatchParams.from_params(ControllerParams(), batch=B),
        dt=1.0,
        stride=1,
    )


def test_adjacent_distances_match_a_brute_force_per_ring_angular_sort():
    rng = np.random.default_rng(3)
    q = rng.normal(0, 20, size=(2, 40, 2))
    q_r = np.array([[1.0, -2.0], [0.0, 0.0]])
    dist = np.linalg.norm(q - q_r[:, None], axis=-1)
    alive = np.ones((2, 40), dtype=bool)
    alive[1, 5] = False
    ring = assign_rings(dist, alive, PLAN.radii)
    got = ring_adjacent_distances(q, q_r, ring, PLAN.n_rings)
    for b in range(2):
        for i in range(PLAN.n_rings):
            idx = np.flatnonzero(ring[b] == i)
            if idx.size < 2:
                assert np.all(np.isnan(got[b, idx]))
                continue
            rel = q[b, idx] - q_r[b]
            order = idx[np.argsort(np.mod(np.arctan2(rel[:, 1], rel[:, 0]), 2 * np.pi))]
            for k, agent in enumerate(order):
                nxt = order[(k + 1) % len(order)]
                assert got[b, agent] == pytest.approx(np.linalg.norm(q[b, nxt] - q[b, agent]))
    assert np.isnan(got[1, 5])


def test_agents_on_their_planned_rings_read_complete_and_formed():
    rng = np.random.default_rng(0)
    leader = (4.0, -3.0)
    frames = [[_on_rings(rng, PLAN, leader), _on_rings(rng, PLAN, leader)]]
    (m0, m1) = ring_metrics(_trajectory(frames, leader), PLAN)
    for m in (m0, m1):
        assert m["final_ring_counts"] == [3, 11, 18, 26] == m["planned_ring_counts"]
        assert m["rings_complete"] and m["formed"]
        assert m["time_rings_complete_s"] == 0.0
        assert m["min_adjacent_distance_ratio_all_frames"] == pytest.approx(1.0, abs=1e-9)
        assert m["min_adjacent_distance_ratio"] is None  # no frame at t >= 80 s
        assert max(m["final_ring_radius_max_error"]) < 1e-12
        assert m["fitness_eq15"] < 1e-9


def test_an_agent_on_the_wrong_ring_is_counted_there():
    rng = np.random.default_rng(1)
    q = _on_rings(rng, PLAN)
    k = int(np.argmin(np.linalg.norm(q, axis=-1)))  # a ring-1 agent
    moved = q.copy()
    moved[k] *= PLAN.radii[1] / PLAN.radii[0]  # now on ring 2's circle
    traj = _trajectory([[q], [moved]], (0.0, 0.0))
    (m,) = ring_metrics(traj, PLAN, settled_after_s=1.0)
    assert m["final_ring_counts"] == [2, 12, 18, 26]
    assert not m["rings_complete"] and not m["formed"]
    assert m["time_rings_complete_s"] is None  # complete at t = 0 but not at the end
    assert m["time_to_form_s"] == 0.0
    # the moved agent's ring-2 neighbours are now closer than d; only frame t = 1 s is "settled"
    assert m["min_adjacent_distance_ratio"] < 1.0 - 1e-3
    assert m["min_adjacent_distance_ratio"] == pytest.approx(m["min_adjacent_distance_ratio_all_frames"])


def test_ring_radius_error_is_relative_to_the_ring():
    rng = np.random.default_rng(2)
    q = _on_rings(rng, PLAN)
    outer = np.flatnonzero(np.abs(np.linalg.norm(q, axis=-1) - PLAN.radii[3]) < 1e-6)
    q[outer[0]] *= 1.05
    (m,) = ring_metrics(_trajectory([[q]], (0.0, 0.0)), PLAN)
    assert m["final_ring_radius_max_error"][3] == pytest.approx(0.05)
    assert m["final_ring_radius_max_error"][0] < 1e-12
    assert m["rings_complete"]


def test_ring_relative_speed_is_measured_against_the_tracked_leader_velocity():
    from dataclasses import replace

    rng = np.random.default_rng(5)
    traj = _trajectory([[_on_rings(rng, PLAN)]] * 3, (0.0, 0.0))
    tracked = np.array([[0.0, 0.0], [0.3, 0.4], [0.0, 0.0]])
    moved = replace(traj, p=traj.p + tracked[:, None, None, :], leader_p_tracked=tracked)
    np.testing.assert_allclose(relative_speed(moved), 0.0, atol=1e-12)
    np.testing.assert_allclose(relative_speed(replace(traj, leader_p_tracked=tracked))[1], 0.5)
