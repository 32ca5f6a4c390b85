"""The ``[initial]`` table: starts from a file or inline arrays, per seed."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.cli import main
from flockform.scenario.config import ConfigError, parse_config
from flockform.scenario.initial import INITIAL_KINDS
from flockform.scenario.runner import initial_state, run_scenario

BASE = {"agents": {"n": 3, "dim": 2}, "simulation": {"t_final": 0.2}}
START = [[1.0, 2.0], [-3.0, 0.5], [0.0, -4.0]]


def _cfg(initial: dict):
    return parse_config(BASE | {"initial": initial})


def test_the_default_start_is_the_seeded_normal_draw():
    cfg = parse_config(BASE | {"agents": {"n": 3, "dim": 2, "init_std": 2.0}})
    assert cfg.initial.kind == "normal" and "normal" in INITIAL_KINDS
    init_ss = np.random.SeedSequence(5).spawn(2)[0]
    expected = np.random.default_rng(init_ss).normal(0.0, 2.0, size=(3, 2))
    np.testing.assert_array_equal(initial_state(cfg, [5]).q[0], expected)


def test_inline_start_is_the_same_for_every_seed_with_zero_velocity():
    state = initial_state(_cfg({"kind": "inline", "positions": START}), [0, 7])
    np.testing.assert_array_equal(state.q, np.array([START, START]))
    assert np.all(state.p == 0) and state.alive.all()


def test_inline_start_per_seed_takes_row_s_for_seed_s():
    rows = [START, [[x + 10.0 for x in a] for a in START], [[x - 10.0 for x in a] for a in START]]
    vel = [[[0.1, 0.0]] * 3, [[0.0, 0.2]] * 3, [[0.3, 0.3]] * 3]
    cfg = _cfg({"kind": "inline", "positions": rows, "velocities": vel})
    state = initial_state(cfg, [2, 0])
    np.testing.assert_array_equal(state.q, np.array([rows[2], rows[0]]))
    np.testing.assert_array_equal(state.p, np.array([vel[2], vel[0]]))
    with pytest.raises(ConfigError, match="initial.positions holds starts for seeds 0..2; seed 3 has none"):
        initial_state(cfg, [3])
    # a member's start depends on its seed only, so a batch run equals the single runs
    both = run_scenario(cfg, seeds=[1, 2])
    one = run_scenario(cfg, seeds=[2])
    np.testing.assert_array_equal(both.trajectory.q[:, 1], one.trajectory.q[:, 0])


@pytest.mark.parametrize("suffix", [".npy", ".csv"])
def test_file_start(tmp_path, suffix):
    q = np.array(START)
    path = tmp_path / f"start{suffix}"
    if suffix == ".npy":
        np.save(path, q)
    else:
        np.savetxt(path, q, delimiter=",")
    vpath = tmp_path / "v.npy"
    np.save(vpath, np.full((3, 2), 0.5))
    state = initial_state(_cfg({"kind": "file", "path": str(path), "velocities_path": str(vpath)}), [0, 1])
    np.testing.assert_array_equal(state.q, np.array([START, START]))
    assert np.all(state.p == 0.5)


def test_bad_starts_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"initial\.positions must have N = agents.n = 3 rows"):
        _cfg({"kind": "inline", "positions": START[:2]})
    with pytest.raises(ConfigError, match=r"initial\.path is required"):
        _cfg({"kind": "file"})
    with pytest.raises(ConfigError, match=r"initial\.positions does not apply to initial.kind = 'file'"):
        _cfg({"kind": "file", "path": "x.npy", "positions": START})
    with pytest.raises(ConfigError, match=r"initial\.kind must be one of 'normal', 'uniform', 'file', 'inline'"):
        _cfg({"kind": "lattice-of-doom"})
    with pytest.raises(ConfigError, match=r"initial\.positions\[0\]\[1\]: must be a finite number; got nan"):
        _cfg({"kind": "inline", "positions": [[1.0, float("nan")]] * 3})
    with pytest.raises(ConfigError, match=r"initial\.path: .*missing\.npy: no such file"):
        initial_state(_cfg({"kind": "file", "path": str(tmp_path / "missing.npy")}), [0])
    bad = tmp_path / "wide.npy"
    np.save(bad, np.zeros((3, 3)))
    with pytest.raises(ConfigError, match=r"D = agents.dim = 2 coordinates; got shape \(3, 3\)"):
        initial_state(_cfg({"kind": "file", "path": str(bad)}), [0])


def test_cli_reports_a_missing_start_file_in_one_line(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'[agents]\nn = 3\n[simulation]\nt_final = 0.2\n[initial]\nkind = "file"\npath = "{tmp_path / "none.csv"}"\n')
    code = main(["run", str(scenario), "--out", str(tmp_path / "r"), "--no-figures"])
    err = capsys.readouterr().err
    assert code == 2 and "initial.path" in err and "no such file" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
