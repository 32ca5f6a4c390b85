"""Initial positions (``[agents] init``): each kind's distribution, per seed, and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.cli import main
from flockform.scenario.runner import initial_state
from flockform.scenario.builtin import get_config


def _q(overrides, seeds=range(40)):
    return initial_state(get_config("polygon-failures", overrides), list(seeds)).q


def test_normal_start_is_the_papers_draw():
    """The default draws N(0, σ²) per coordinate from the seed's first child stream, as before the dispatch."""
    q = _q({}, [5])
    init_ss, _ = np.random.SeedSequence(5).spawn(2)
    np.testing.assert_array_equal(q[0], np.random.default_rng(init_ss).normal(0.0, 10.0, size=(8, 2)))


def test_box_start_fills_the_box_around_its_centre():
    q = _q({"agents.init": "box", "agents.init_half_width": 4.0, "agents.init_center": [10.0, -3.0], "agents.n": 50})
    rel = q - np.array([10.0, -3.0])
    assert np.all(np.abs(rel) <= 4.0)
    # uniform on [-4, 4]: mean 0, variance 16/3 (2000 draws per axis)
    np.testing.assert_allclose(rel.reshape(-1, 2).mean(axis=0), 0.0, atol=0.35)
    np.testing.assert_allclose(rel.reshape(-1, 2).var(axis=0), 16 / 3, rtol=0.1)


@pytest.mark.parametrize("dim", [2, 3])
def test_annulus_start_is_uniform_over_the_shell(dim):
    over = {"agents.init": "annulus", "agents.init_radii": [2.0, 6.0], "agents.n": 50, "agents.dim": dim, "leader.origin": [0.0] * dim, "leader.velocity": [0.5] + [0.0] * (dim - 1)}
    r = np.linalg.norm(_q(over), axis=-1).ravel()
    assert r.min() >= 2.0 and r.max() <= 6.0
    # uniform in area (volume): P(r < m) = (m^D − 2^D) / (6^D − 2^D); the median m solves it = 1/2
    m = ((2.0**dim + 6.0**dim) / 2) ** (1 / dim)
    assert abs(np.mean(r < m) - 0.5) < 0.05


def test_lattice_start_is_a_centred_lattice_and_jitter_differs_per_seed():
    q = _q({"agents.init": "lattice", "agents.init_spacing": 2.0, "agents.n": 9}, [0, 1])
    expect = np.array([(x, y) for x in (-2.0, 0.0, 2.0) for y in (-2.0, 0.0, 2.0)])
    np.testing.assert_allclose(q[0], expect)
    np.testing.assert_array_equal(q[0], q[1])
    j = _q({"agents.init": "lattice", "agents.init_spacing": 2.0, "agents.n": 9, "agents.init_jitter": 0.1}, [0, 1])
    assert not np.array_equal(j[0], j[1]) and np.max(np.abs(j[0] - expect)) < 0.6


def test_each_member_equals_its_single_seed_run():
    over = {"agents.init": "annulus", "agents.init_radii": [1.0, 3.0]}
    np.testing.assert_array_equal(_q(over, [3, 4])[1], _q(over, [4])[0])


@pytest.mark.parametrize("value, field", [
    ("init=disc", "agents.init"),
    ("init_radii=[5, 2]", "agents.init_radii"),
    ("init_half_width=0", "agents.init_half_width"),
    ("init_center=[1, 2, 3]", "agents.init_center"),
    ("init_jitter=-1", "agents.init_jitter"),
])
def test_bad_start_settings_exit_2_naming_the_field(value, field, tmp_path, capsys):
    assert main(["run", "polygon-failures", "--out", str(tmp_path / "r"), "--set", f"agents.{value}"]) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1
