"""Run directory: atomic writes, NetCDF trajectory, meta/metrics, load_run round trip."""

from __future__ import annotations

import json
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from flockform import load_run, run_scenario
from flockform.scenario.config import load_config
from flockform.io import atomic_path, atomic_write_text, begin_run, load_trajectory, metrics_document, save_trajectory, write_run
from flockform.errors import InputError
from flockform.io.atomic import TMP_MARKER

SHORT = {"simulation.t_final": 3.0, "failures.window": [0.5, 2.5], "failures.min_separation": 0.2, "failures.count": 2}


@pytest.fixture(scope="module")
def two_seed_result():
    return run_scenario("polygon-failures", seeds=[4, 7], overrides=SHORT)


def _leftovers(folder):
    return [p.name for p in folder.iterdir() if TMP_MARKER in p.name]


def test_atomic_write_replaces_whole_file(tmp_path):
    target = tmp_path / "a.txt"
    atomic_write_text(target, "old")
    atomic_write_text(target, "new content")
    assert target.read_text() == "new content"
    assert _leftovers(tmp_path) == []


def test_crash_mid_write_leaves_no_complete_looking_file(tmp_path):
    target = tmp_path / "metrics.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text('{"formed": tr')  # half of the document
            raise RuntimeError("killed")
    assert not target.exists()
    assert _leftovers(tmp_path) == []


def test_crash_mid_write_keeps_previous_version(tmp_path):
    target = tmp_path / "config.toml"
    atomic_write_text(target, "seed = 1\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text("seed = ")
            raise KeyboardInterrupt
    assert target.read_text() == "seed = 1\n"


def test_temporary_name_is_hidden_and_keeps_suffix(tmp_path):
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name.startswith(".") and TMP_MARKER in tmp.name and tmp.suffix == ".png"
        tmp.write_bytes(b"x")


def test_trajectory_crash_leaves_no_netcdf(tmp_path, two_seed_result, monkeypatch):
    import xarray as xr

    def half_write(self, path, **kwargs):
        open(path, "wb").write(b"\x89HDF\r\n\x1a\n partial")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_write)
    with pytest.raises(OSError):
        save_trajectory(tmp_path / "trajectory.nc", two_seed_result.trajectory, two_seed_result.seeds)
    assert list(tmp_path.iterdir()) == []


def test_trajectory_round_trip(tmp_path, two_seed_result):
    traj = two_seed_result.trajectory
    save_trajectory(tmp_path / "t.nc", traj, [4, 7], {"note": "x"})
    back, seeds, attrs = load_trajectory(tmp_path / "t.nc")
    assert seeds == [4, 7] and attrs["note"] == "x"
    for name in ("t", "q", "p", "alive", "leader_q", "leader_p", "leader_p_tracked", "d_L", "spacing", "n_agents"):
        a, b = getattr(traj, name), getattr(back, name)
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert vars(back.params).keys() == vars(traj.params).keys()
    for k, v in vars(traj.params).items():
        np.testing.assert_array_equal(getattr(back.params, k), v)
    assert back.events == traj.events and back.dt == traj.dt and back.stride == traj.stride


def test_netcdf_is_self_describing(tmp_path, two_seed_result):
    import xarray as xr

    save_trajectory(tmp_path / "t.nc", two_seed_result.trajectory, [4, 7])
    ds = xr.load_dataset(tmp_path / "t.nc", engine="h5netcdf")
    assert ds["q"].dims == ("time", "member", "agent", "space")
    assert ds["time"].attrs["units"] == "s"
    assert list(ds["seed"].values) == [4, 7]
    assert list(ds["space"].values) == ["x", "y"]


def test_load_run_round_trip(tmp_path, two_seed_result):
    r = two_seed_result
    write_run(tmp_path / "run", r.config, r.trajectory, r.seeds, r.metrics, argv=["flockform", "run", "x"])
    run = load_run(tmp_path / "run")
    assert run.complete
    assert run.config == r.config
    assert run.seeds == [4, 7]
    assert run.metrics == r.metrics
    np.testing.assert_array_equal(run.trajectory.q, r.trajectory.q)
    np.testing.assert_array_equal(run.trajectory.alive, r.trajectory.alive)
    assert run.meta["argv"] == ["flockform", "run", "x"]


def test_config_toml_reloads_to_the_same_config(tmp_path, two_seed_result):
    write_run(tmp_path, two_seed_result.config, two_seed_result.trajectory, [4, 7], two_seed_result.metrics)
    assert load_config(tmp_path / "config.toml") == two_seed_result.config
    tomllib.loads((tmp_path / "config.toml").read_text())


def test_meta_records_provenance(tmp_path, two_seed_result):
    import flockform

    write_run(tmp_path, two_seed_result.config, two_seed_result.trajectory, [4, 7], two_seed_result.metrics, argv=["a"])
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["flockform_version"] == flockform.__version__
    assert meta["seeds"] == [4, 7] and meta["seed"] == 4
    assert meta["start_utc"] <= meta["end_utc"]
    assert "git_commit" in meta and meta["status"] == "complete"
    assert set(meta["files"]) == {"config.toml", "trajectory.nc", "metrics.json"}


def test_interrupted_run_is_marked_running(tmp_path, two_seed_result):
    begin_run(tmp_path, two_seed_result.config, [4, 7], ["a"])
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["status"] == "running" and meta["end_utc"] is None
    with pytest.raises(FileNotFoundError, match="missing trajectory.nc"):
        load_run(tmp_path)


def test_metrics_document_shapes():
    assert metrics_document([{"formed": True}], [3]) == {"formed": True}
    doc = metrics_document([{"formed": True}, {"formed": False}], [3, 5])
    assert doc["seeds"] == [3, 5] and [m["formed"] for m in doc["members"]] == [True, False]
    with pytest.raises(ValueError, match="one entry per seed"):
        metrics_document([{}], [1, 2])


def test_load_run_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such run directory"):
        load_run(tmp_path / "nope")


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("trajectory.nc", "not netcdf", "trajectory.nc: not a readable NetCDF-4 file"),
        ("meta.json", "{bad", "meta.json: invalid JSON"),
        ("metrics.json", "[1", "metrics.json: invalid JSON"),
    ],
)
def test_load_run_corrupt_file_names_it(name, content, message, tmp_path, two_seed_result):
    r = two_seed_result
    write_run(tmp_path, r.config, r.trajectory, r.seeds, r.metrics)
    (tmp_path / name).write_text(content)
    with pytest.raises(ValueError, match=message):
        load_run(tmp_path)


def test_animate_corrupt_trajectory_exits_2(tmp_path, two_seed_result, capsys):
    from flockform.cli import main

    r = two_seed_result
    write_run(tmp_path, r.config, r.trajectory, r.seeds, r.metrics)
    (tmp_path / "trajectory.nc").write_bytes(b"\x00" * 64)
    assert main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'trajectory.nc'}: not a readable NetCDF-4 file" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_dumps_finite_writes_standard_json():
    import json

    import numpy as np

    from flockform.io.rundir import dumps_finite

    text = dumps_finite({"a": float("nan"), "b": [np.float32("inf"), np.float64(1.5)], "c": np.int64(3)})
    assert json.loads(text) == {"a": None, "b": [None, 1.5], "c": 3.0}


# ---------------------------------------------------------------- simulation.record_agents
def test_record_agents_keeps_the_first_k_agents_and_every_agents_metrics(tmp_path, two_seed_result):
    """write_run with simulation.record_agents = 3: trajectory.nc holds agents 0-2 of the same run, metrics unchanged."""
    import xarray as xr

    r = two_seed_result
    cfg = r.config.model_copy(update={"simulation": r.config.simulation.model_copy(update={"record_agents": 3})})
    write_run(tmp_path / "part", cfg, r.trajectory, r.seeds, r.metrics)
    write_run(tmp_path / "full", r.config, r.trajectory, r.seeds, r.metrics)
    part, full = load_run(tmp_path / "part"), load_run(tmp_path / "full")
    assert part.metrics == full.metrics == r.metrics
    assert part.trajectory.q.shape == (len(r.trajectory.t), 2, 3, 2)
    for name in ("q", "p", "alive"):
        np.testing.assert_array_equal(getattr(part.trajectory, name), getattr(r.trajectory, name)[:, :, :3], err_msg=name)
    for name in ("n_agents", "spacing", "d_L", "leader_q"):  # the whole swarm's series stay
        np.testing.assert_array_equal(getattr(part.trajectory, name), getattr(r.trajectory, name), err_msg=name)
    assert part.trajectory.n_swarm == 8 and part.trajectory.is_subset and not full.trajectory.is_subset
    assert part.trajectory.held_agents.tolist() == [0, 1, 2] and part.trajectory.events == r.trajectory.events
    ds = xr.load_dataset(tmp_path / "part" / "trajectory.nc", engine="h5netcdf")
    assert ds.attrs["swarm_agents"] == 8 and ds["agent"].values.tolist() == [0, 1, 2]
    assert xr.load_dataset(tmp_path / "full" / "trajectory.nc", engine="h5netcdf").attrs["swarm_agents"] == 8
    assert (tmp_path / "part" / "trajectory.nc").stat().st_size < (tmp_path / "full" / "trajectory.nc").stat().st_size


def test_any_agent_subset_round_trips_through_netcdf(tmp_path, two_seed_result):
    sub = two_seed_result.trajectory.agents(np.array([1, 4, 6]))
    save_trajectory(tmp_path / "t.nc", sub, [4, 7])
    back, _, _ = load_trajectory(tmp_path / "t.nc")
    assert back.held_agents.tolist() == [1, 4, 6] and back.n_swarm == 8
    np.testing.assert_array_equal(back.q, two_seed_result.trajectory.q[:, :, [1, 4, 6]])


def test_load_run_refuses_a_config_whose_record_agents_does_not_match(tmp_path, two_seed_result):
    r = two_seed_result
    cfg = r.config.model_copy(update={"simulation": r.config.simulation.model_copy(update={"record_agents": 3})})
    write_run(tmp_path / "run", cfg, r.trajectory, r.seeds, r.metrics)
    text = (tmp_path / "run" / "config.toml").read_text().replace("record_agents = 3", "record_agents = 4")
    (tmp_path / "run" / "config.toml").write_text(text)
    with pytest.raises(ValueError, match="record_agents"):
        load_run(tmp_path / "run")


def test_leader_p_tracked_round_trips_and_an_older_file_falls_back_to_leader_p(tmp_path, two_seed_result):
    import xarray as xr

    traj = replace(two_seed_result.trajectory, leader_p_tracked=two_seed_result.trajectory.leader_p + 1.0)
    save_trajectory(tmp_path / "t.nc", traj, [4, 7])
    back, _, _ = load_trajectory(tmp_path / "t.nc")
    np.testing.assert_array_equal(back.leader_p_tracked, traj.leader_p + 1.0)
    with xr.open_dataset(tmp_path / "t.nc") as ds:
        ds.load().drop_vars("leader_p_tracked").to_netcdf(tmp_path / "old.nc")
    old, _, _ = load_trajectory(tmp_path / "old.nc")
    np.testing.assert_array_equal(old.leader_p_tracked, traj.leader_p)


def test_a_leader_p_tracked_of_another_shape_is_refused(two_seed_result):
    traj = two_seed_result.trajectory
    with pytest.raises(InputError, match="leader_p_tracked must have the shape of leader_p"):
        replace(traj, leader_p_tracked=traj.leader_p[:, :1])
