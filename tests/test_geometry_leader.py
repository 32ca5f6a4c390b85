import numpy as np
import pytest

from flockform import Stationary, StationaryThenConstant, Waypoints, polygon_spacing


@pytest.mark.parametrize("n,d_L,expected", [(31, 5, 1.0117), (10, 5, 3.0902), (12, 5, 2.5882), (3, 5, 8.6603), (5, 5, 5.8779), (6, 5, 5.0)])
def test_eq8_matches_paper_numbers(n, d_L, expected):
    assert polygon_spacing(n, d_L) == pytest.approx(expected, abs=5e-5)


def test_eq8_bad_input():
    with pytest.raises(ValueError, match="n_agents"):
        polygon_spacing(1, 5)
    with pytest.raises(ValueError, match="d_L"):
        polygon_spacing(5, 0)


LEADERS = [
    Stationary(np.array([1.0, 2.0])),
    StationaryThenConstant(np.array([0.0, 0.0]), np.array([0.5, -0.2]), t0=20.0),
    StationaryThenConstant(np.array([0.0, 0.0, 1.0]), np.array([0.5, -0.2, 0.1]), t0=3.0),
    Waypoints(np.array([0.0, 10.0, 30.0]), np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 10.0]])),
]


@pytest.mark.parametrize("leader", LEADERS)
def test_leader_velocity_is_derivative_of_position(leader):
    e = 1e-6
    for t in np.linspace(0.05, 40, 97):
        if any(abs(t - s) < 1e-3 for s in (3.0, 10.0, 20.0, 30.0)):
            continue
        fd = (leader.position(t + e) - leader.position(t - e)) / (2 * e)
        assert np.allclose(fd, leader.velocity(t), atol=1e-6)
        assert leader.position(t).shape == (leader.dim,)


def test_leader_bad_input():
    with pytest.raises(ValueError, match="origin"):
        Stationary(np.array([1.0]))
    with pytest.raises(ValueError, match="velocity_after"):
        StationaryThenConstant(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="t0"):
        StationaryThenConstant(np.zeros(2), np.zeros(2), t0=-1)
    with pytest.raises(ValueError, match="strictly increasing"):
        Waypoints(np.array([0.0, 0.0]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="points"):
        Waypoints(np.array([0.0, 1.0]), np.zeros((3, 2)))
