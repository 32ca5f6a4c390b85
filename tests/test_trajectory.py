"""Trajectory: batch members, agent subsets (simulation.record_agents, figure samples) and their guards."""

from __future__ import annotations

import numpy as np
import pytest

from flockform import run_scenario
from flockform.metrics.formation import distance_rmse, fitness_eq15, formed_mask, min_inter_agent_distance


@pytest.fixture(scope="module")
def traj():
    return run_scenario("polygon-failures", seeds=[2, 3], overrides={"simulation.t_final": 1.0}).trajectory


def test_recorded_keeps_agents_0_to_k_minus_1(traj):
    sub = traj.recorded(3)
    np.testing.assert_array_equal(sub.q, traj.q[:, :, :3])
    assert sub.held_agents.tolist() == [0, 1, 2] and sub.n_swarm == 8 and sub.subset_note == "3 of 8 agents recorded"
    assert traj.recorded(None) is traj and traj.recorded(8) is traj and sub.recorded(2) is sub
    with pytest.raises(ValueError, match=r"simulation.record_agents must be in \[1, agents.n = 8\]; got 9"):
        traj.recorded(9)


def test_subsets_compose_and_survive_member(traj):
    sample = traj.agents(np.array([1, 3, 5, 7])).agents(np.array([0, 2]))
    assert sample.held_agents.tolist() == [1, 5] and sample.n_swarm == 8
    np.testing.assert_array_equal(sample.q, traj.q[:, :, [1, 5]])
    one = sample.member(1)
    assert one.held_agents.tolist() == [1, 5] and one.n_swarm == 8
    np.testing.assert_array_equal(one.q[:, 0], traj.q[:, 1, [1, 5]])


def test_agent_index_is_checked(traj):
    from dataclasses import replace

    with pytest.raises(ValueError, match="strictly increasing"):
        replace(traj, agent_index=np.array([0, 0, 1, 2, 3, 4, 5, 6]), swarm_size=9)
    with pytest.raises(ValueError, match="needs agent_index"):
        replace(traj, swarm_size=9)


@pytest.mark.parametrize("metric", [fitness_eq15, distance_rmse, formed_mask, min_inter_agent_distance])
def test_whole_swarm_metrics_refuse_a_subset(traj, metric):
    metric(traj)  # every agent: fine
    with pytest.raises(ValueError, match=rf"{metric.__name__} needs every agent; this trajectory holds 3 of the swarm's 8 agents"):
        metric(traj.recorded(3))


def test_leader_p_tracked_survives_members_subsets_and_the_plane_frame(traj):
    from dataclasses import replace

    from flockform.scenario.features.formation import in_plane_frame

    marked = replace(traj, leader_p_tracked=traj.leader_p + np.arange(traj.t.size)[:, None])
    for part in (marked.member(1), marked.agents(np.array([0, 2])), marked.recorded(3)):
        np.testing.assert_array_equal(part.leader_p_tracked, marked.leader_p_tracked)
    # rotated into the plane frame like leader_p: give both the same 3-D vectors
    v3 = np.pad(marked.leader_p_tracked, ((0, 0), (0, 1)))
    zeros = np.zeros(marked.q.shape[:3] + (3,))
    spun = in_plane_frame(replace(marked, q=zeros, p=zeros, leader_q=np.zeros_like(v3), leader_p=v3, leader_p_tracked=v3), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(spun.leader_p_tracked, spun.leader_p)
    assert not np.allclose(spun.leader_p, v3)
