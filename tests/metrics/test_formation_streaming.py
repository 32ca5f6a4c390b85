"""The k-d tree pair metrics for large N equal the dense (N, N) reference."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.metrics import formation as metrics
from flockform.metrics.formation import TREE_MIN_N, adjacent_distances, min_inter_agent_distance, pairwise_distances
from flockform.params import BatchParams, ControllerParams
from flockform.trajectory import Trajectory


def _traj(q: np.ndarray, alive: np.ndarray) -> Trajectory:
    T, B, N, D = q.shape
    return Trajectory(
        t=np.arange(T) * 0.1, q=q, p=np.zeros_like(q), alive=alive, leader_q=np.zeros((T, D)), leader_p=np.zeros((T, D)),
        d_L=np.ones((T, B)), spacing=np.ones((T, B)), n_agents=np.full((T, B), N),
        params=BatchParams.from_params(ControllerParams(), batch=B), dt=0.1, stride=1,
    )


def _dense_shortest(q, alive):
    """The n_alive shortest pair distances (one for two agents), NaN-padded: sorted full matrix."""
    out = np.full(q.shape[:-1], np.nan)
    for idx in np.ndindex(q.shape[:-2]):
        dist = pairwise_distances(q[idx], alive[idx])
        iu = np.triu_indices(q.shape[-2], k=1)
        vals = np.sort(dist[iu])
        n = int(alive[idx].sum())
        want = 1 if n == 2 else (n if n > 2 else 0)
        out[idx][:want] = vals[:want]
    return out


@pytest.mark.parametrize("dim", [2, 3])
def test_tree_shortest_adjacency_equals_dense(dim):
    rng = np.random.default_rng(dim)
    T, B, N = 2, 2, TREE_MIN_N + 40
    q = rng.normal(0.0, 5.0, (T, B, N, dim))
    q[0, 0, 10] = q[0, 0, 11]  # a coincident pair (distance 0)
    q[1, 1, :50] = rng.uniform(0, 0.5, (50, dim))  # a dense cluster: many short pairs near one agent
    alive = rng.random((T, B, N)) > 0.1
    got = adjacent_distances(q, alive, "shortest")
    np.testing.assert_allclose(got, _dense_shortest(q, alive), rtol=0, atol=1e-12)
    assert got[0, 0, 0] == 0.0 or not (alive[0, 0, 10] and alive[0, 0, 11])


def test_tree_shortest_with_two_and_one_alive():
    q = np.random.default_rng(3).normal(size=(1, 2, TREE_MIN_N, 2))
    alive = np.zeros((1, 2, TREE_MIN_N), dtype=bool)
    alive[0, 0, [3, 9]] = True
    alive[0, 1, 5] = True
    got = adjacent_distances(q, alive, "shortest")
    assert got[0, 0, 0] == pytest.approx(np.linalg.norm(q[0, 0, 3] - q[0, 0, 9]), abs=1e-14)
    assert np.isnan(got[0, 0, 1:]).all() and np.isnan(got[0, 1]).all()


@pytest.mark.parametrize("n", [40, TREE_MIN_N + 10])
def test_min_inter_agent_distance_equals_brute_force(n):
    rng = np.random.default_rng(n)
    T, B = 3, 2
    q = rng.uniform(-10.0, 10.0, (T, B, n, 2))
    alive = rng.random((T, B, n)) > 0.2
    alive[:, 1] = False
    alive[1, 1, [0, 1]] = True  # member 1: one pair alive in one frame only
    expected = np.array([min(np.linalg.norm(q[t, b, i] - q[t, b, j]) for t in range(T) for i in range(n) for j in range(i + 1, n) if alive[t, b, i] and alive[t, b, j]) for b in range(B)])
    np.testing.assert_allclose(min_inter_agent_distance(_traj(q, alive)), expected, rtol=0, atol=1e-13)


def test_min_inter_agent_distance_is_inf_without_pairs():
    q = np.zeros((2, 1, 5, 2))
    alive = np.zeros((2, 1, 5), dtype=bool)
    alive[:, 0, 0] = True
    assert min_inter_agent_distance(_traj(q, alive))[0] == np.inf
    assert metrics.TREE_MIN_N > 5


def test_per_frame_metrics_in_frame_blocks_equal_one_block(monkeypatch):
    """formed_mask and relative_speed_max give the same arrays whatever the block of frames (one frame, a few, all)."""
    from flockform.geometry import polygon_spacing

    rng = np.random.default_rng(3)
    T, B, N = 23, 3, 12
    angle = 2 * np.pi * np.arange(N) / N
    ring = 5.0 * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    q = ring + rng.normal(0.0, 0.02, (T, B, N, 2)) * (np.arange(T)[:, None, None, None] % 3 == 0)
    alive = np.ones((T, B, N), dtype=bool)
    alive[15:, 1, 4] = False
    traj = _traj(q, alive)
    traj = Trajectory(**{**vars(traj), "p": rng.normal(0.0, 0.01, q.shape), "d_L": np.full((T, B), 5.0), "spacing": np.full((T, B), float(polygon_spacing(N, 5.0)))})
    whole_formed, whole_speed = metrics.formed_mask(traj), metrics.relative_speed_max(traj)
    assert whole_formed.any() and not whole_formed.all()
    for agent_frames in (1, 2 * B * N, 5 * B * N + 1):
        monkeypatch.setattr(metrics, "FRAME_BLOCK_AGENT_FRAMES", agent_frames)
        blocks = metrics.frame_blocks(traj)
        assert [f.start for f in blocks] == list(range(0, T, max(1, agent_frames // (B * N))))
        np.testing.assert_array_equal(metrics.formed_mask(traj), whole_formed)
        np.testing.assert_array_equal(metrics.relative_speed_max(traj), whole_speed)
