"""Every command through ``main(argv)`` (exit codes, one-line errors) and typer's CliRunner."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from flockform import load_run
from flockform.cli import app, main
from flockform.cli.run import parse_seeds, parse_set
from flockform.cli.app import BadInput
from flockform.scenario.builtin import get_config, scenario_names

FAST = ["--set", "simulation.t_final=1.5"]
METRIC_KEYS = {
    "formed",
    "time_to_form_s",
    "final_alive",
    "final_leader_distance_max_error",
    "final_spacing_max_error",
    "fitness_eq15",
    "fitness_rule",
    "min_inter_agent_distance",
}


def run_main(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_scenarios_lists_each_with_description():
    result = CliRunner().invoke(app, ["scenarios"])
    assert result.exit_code == 0
    lines = result.output.strip().splitlines()
    assert len(lines) == len(scenario_names())
    pf = next(line for line in lines if line.startswith("polygon-failures"))
    assert "five fail" in pf


def test_config_prints_resolved_toml_with_overrides():
    result = CliRunner().invoke(app, ["config", "polygon-failures", "--set", "gains.c1_alpha=7", "--set", "leader.velocity=[1,0]", "--seed", "9"])
    assert result.exit_code == 0, result.output
    data = tomllib.loads(result.output)
    assert data["gains"]["c1_alpha"] == 7.0
    assert data["leader"]["velocity"] == [1.0, 0.0]
    assert data["seed"] == 9
    assert data["simulation"]["backend"] == "auto"  # defaults are filled in
    assert get_config("polygon-failures", {"gains.c1_alpha": 7, "leader.velocity": [1, 0], "seed": 9}).model_dump(mode="json")["gains"] == data["gains"]


def test_run_writes_the_run_directory(tmp_path, capsys):
    out = tmp_path / "r"
    code, stdout, err = run_main(["run", "polygon-failures", "--out", str(out), "--no-figures", *FAST], capsys)
    assert code == 0, err
    assert f"run directory: {out}" in stdout
    for name in ("config.toml", "meta.json", "trajectory.nc", "metrics.json"):
        assert (out / name).is_file(), name
    assert not (out / "figures").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["fitness_rule"].startswith("final-time")
    assert isinstance(metrics["formed"], bool) and metrics["final_alive"] == 8
    assert metrics["reformation_report"][0]["n_agents"] == 8
    meta = json.loads((out / "meta.json").read_text())
    assert meta["argv"][:3] == ["flockform", "run", "polygon-failures"]
    assert meta["status"] == "complete" and meta["seeds"] == [1]
    assert load_run(out).trajectory.t[-1] == pytest.approx(1.5)


def test_run_several_seeds(tmp_path, capsys):
    out = tmp_path / "r"
    code, stdout, err = run_main(["run", "polygon-failures", "--out", str(out), "--seed", "3", "--seeds", "5:7", "--no-figures", "--set", "simulation.t_final=0.5"], capsys)
    assert code == 0, err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["seeds"] == [3, 5, 6]
    assert [m["seed"] for m in doc["members"]] == [3, 5, 6]
    assert all(METRIC_KEYS <= set(m) for m in doc["members"])
    assert tomllib.loads((out / "config.toml").read_text())["seed"] == 3
    assert load_run(out).trajectory.batch_size == 3
    assert stdout.count("seed ") >= 3


def test_same_seed_same_numbers(tmp_path, capsys):
    for name in ("a", "b"):
        assert run_main(["run", "polygon-failures", "--out", str(tmp_path / name), "--no-figures", *FAST], capsys)[0] == 0
    a, b = load_run(tmp_path / "a"), load_run(tmp_path / "b")
    assert (a.trajectory.q == b.trajectory.q).all() and a.metrics == b.metrics


@pytest.mark.parametrize("name", scenario_names())
def test_every_builtin_scenario_runs_a_few_steps(name, tmp_path, capsys):
    code, _, err = run_main(["run", name, "--out", str(tmp_path), "--no-figures", "--set", "simulation.t_final=0.3"], capsys)
    assert code == 0, err


def test_run_from_a_toml_path_and_rerun_from_config_toml(tmp_path, capsys):
    first = tmp_path / "first"
    assert run_main(["run", "polygon-failures", "--out", str(first), "--no-figures", *FAST], capsys)[0] == 0
    second = tmp_path / "second"
    assert run_main(["run", str(first / "config.toml"), "--out", str(second), "--no-figures"], capsys)[0] == 0
    assert (load_run(first).trajectory.q == load_run(second).trajectory.q).all()


def test_run_with_animation_format(tmp_path, capsys):
    out = tmp_path / "r"
    code, _, err = run_main(["run", "polygon-failures", "--out", str(out), "--no-figures", "--format", "mp4", "--set", "simulation.t_final=0.4"], capsys)
    assert code == 0, err
    assert b"ftyp" in (out / "animation.mp4").read_bytes()[:12]
    assert "animation.mp4" in json.loads((out / "meta.json").read_text())["files"]


def test_animate_command(tmp_path, capsys):
    out = tmp_path / "r"
    assert run_main(["run", "polygon-failures", "--out", str(out), "--no-figures", *FAST], capsys)[0] == 0
    code, stdout, err = run_main(["animate", str(out), "--format", "gif", "--max-frames", "6"], capsys)
    assert code == 0, err
    gif = out / "animation.gif"
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert "animation.gif" in json.loads((out / "meta.json").read_text())["files"]


def test_run_records_an_agent_subset_end_to_end(tmp_path, capsys):
    """--set simulation.record_agents=3: trajectory.nc holds agents 0-2, metrics and the whole-swarm figures every agent."""
    full, part = tmp_path / "full", tmp_path / "part"
    assert run_main(["run", "polygon-failures", "--out", str(full), "--no-figures", *FAST], capsys)[0] == 0
    code, stdout, err = run_main(["run", "polygon-failures", "--out", str(part), "--animate", "--format", "gif", "--report",
                                  "--set", "simulation.record_agents=3", *FAST], capsys)
    assert code == 0, err
    assert "trajectory.nc: 3 of 8 agents recorded" in stdout
    assert json.loads((part / "metrics.json").read_text()) == json.loads((full / "metrics.json").read_text())
    a, b = load_run(full).trajectory, load_run(part).trajectory
    assert b.q.shape[2] == 3 and b.n_swarm == 8 and b.subset_note == "3 of 8 agents recorded"
    assert np.array_equal(b.q, a.q[:, :, :3]) and np.array_equal(b.p, a.p[:, :, :3])
    for name in ("trajectories", "leader_distances", "spacing", "rmse", "final_formation"):
        assert (part / "figures" / f"{name}.png").is_file(), name
    html = (part / "report.html").read_text()
    assert "3 of 8 agents recorded" in html and "drawn from all 8 agents by flockform run" in html
    assert (part / "animation.gif").read_bytes()[:6] == b"GIF89a"
    code, _, err = run_main(["animate", str(part), "--format", "gif", "--max-frames", "4"], capsys)
    assert code == 0, err
    code, _, err = run_main(["report", str(part), str(full), "--out", str(tmp_path / "both.html")], capsys)
    assert code == 0, err
    assert "Left out: part" in (tmp_path / "both.html").read_text()


def test_plot_functions_command(tmp_path):
    result = CliRunner().invoke(app, ["plot-functions", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for stem in ("fig1_action", "fig2_leader"):
        assert (tmp_path / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"


def test_plot_functions_bad_inputs(tmp_path, capsys):
    code, _, err = run_main(["plot-functions", "--out", str(tmp_path), "--set", "shape.kappa=2"], capsys)
    assert code == 2 and "shape.kappa: Input should be less than 2" in err
    code, _, err = run_main(["plot-functions", "--out", str(tmp_path), "--d", "0"], capsys)
    assert code == 2 and "--d must be > 0" in err
    code, _, err = run_main(["plot-functions", "--out", str(tmp_path), "--d", "inf"], capsys)
    assert code == 2 and "--d must be > 0 and finite; got inf" in err
    assert list(tmp_path.iterdir()) == []


BAD_CONFIGS = [
    (["--set", "gains.c3=1"], "gains.c3: unknown key; allowed keys: c1_alpha, c2_alpha"),
    (["--set", "nonsense=1"], "nonsense: unknown key; allowed keys: name, description, seed"),
    (["--set", "shape.a=6", "--set", "shape.b=5"], "a must satisfy 0 < a <= b (eq. 5); got a=6.0, b=5.0"),
    (["--set", "shape.eps=1"], "shape.eps: Input should be less than 1; got 1 (σ-norm ε of the α interaction, 0 < ε < 1)"),
    (["--set", "agents.n=2"], "agents.n: Input should be greater than or equal to 3; got 2"),
    (["--set", "simulation.dt=-0.1"], "simulation.dt: Input should be greater than 0; got -0.1 (sampling time in s, 0 < dt <= 1)"),
    (["--set", "simulation.integrator=rk4"], "simulation.integrator: Input should be 'euler' or 'semi-implicit'; got 'rk4'"),
    (["--set", "shape.kappa=2.5"], "shape.kappa: Input should be less than 2; got 2.5"),
    (["--set", "gains.c1_alpha=fast"], "gains.c1_alpha: Input should be a valid number"),
    (["--set", "failures.count=6"], "failures.count must be <= agents.n - 3 = 5; got 6"),
    (["--set", "simulation.record_agents=0"], "simulation.record_agents: Input should be greater than or equal to 1; got 0"),
    (["--set", "simulation.record_agents=9"], "simulation.record_agents must be in [1, agents.n = 8]; got 9"),
    (["--set", "simulation.record_agents=2.5"], "simulation.record_agents: Input should be a valid integer"),
    (["--set", "simulation.record_agents=true"], "simulation.record_agents: must be a number, not a boolean"),
    (["--set", "leader.velocity=[1]"], "leader.velocity: List should have at least 2 items"),
    (["--set", "failures.window=[0, inf]"], "failures.window[1]: must be a finite number; got inf"),
    (["--set", "failures.count=0", "--set", "failures.events=[[nan, 1]]"], "failures.events[0][0]: must be a finite number; got nan"),
    (["--set", "leader.t0=inf"], "leader.t0: must be a finite number; got inf"),
    (
        ["--set", "leader.kind='waypoints'", "--set", "leader.times=[0, 10]", "--set", "leader.points=[[0, 0], [1]]"],
        "leader.points[1] must have agents.dim=2 entries; got 1",
    ),
    (["--set", "gains.c1_alpha"], "--set 'gains.c1_alpha': expected key=value"),
    (["--seeds", "5:2"], "--seeds '5:2': expected A:B with 0 <= A < B"),
    (["--seed", "1", "--seed", "1"], "seeds must be distinct"),
    (["--seed", str(2**63)], f"seed must be in [0, 2**63 - 1] (stored as a 64-bit integer); got {2**63}"),
    (["--set", f"seed={2**63}"], f"seed must be in [0, 2**63 - 1] (stored as a 64-bit integer); got {2**63}"),
]


@pytest.mark.parametrize("args, message", BAD_CONFIGS, ids=[" ".join(a) for a, _ in BAD_CONFIGS])
def test_bad_configuration_exits_2_with_one_line(args, message, tmp_path, capsys):
    code, stdout, err = run_main(["run", "polygon-failures", "--out", str(tmp_path / "r"), *args], capsys)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "r" / "trajectory.nc").exists()


def test_bad_scenario_files(tmp_path, capsys):
    broken = tmp_path / "broken.toml"
    broken.write_text("[gains\nc1_alpha = 1")
    code, _, err = run_main(["run", str(broken)], capsys)
    assert code == 2 and f"{broken}: invalid TOML" in err
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[gains]\nc1_alfa = 1\n")
    code, _, err = run_main(["config", str(unknown)], capsys)
    assert code == 2 and f"{unknown}: gains.c1_alfa: unknown key" in err
    code, _, err = run_main(["run", "no-such-scenario"], capsys)
    assert code == 2 and "unknown scenario 'no-such-scenario'; built-in scenarios: " in err and "polygon-failures" in err


def test_unreadable_scenario_files_exit_2_with_one_line(tmp_path, capsys):
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe[gains]\n")
    for path, message in ((folder, "cannot read"), (binary, "not a UTF-8 text file")):
        code, _, err = run_main(["config", str(path)], capsys)
        assert code == 2 and f"{path}: {message}" in err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_animate_bad_inputs(tmp_path, capsys):
    code, _, err = run_main(["animate", str(tmp_path / "missing")], capsys)
    assert code == 2 and "no such run directory" in err
    code, _, err = run_main(["animate", str(tmp_path), "--format", "avi"], capsys)
    assert code == 2 and "--format must be one of ['mp4', 'gif']; got 'avi'" in err
    code, _, err = run_main(["animate", str(tmp_path), "--fps", "0"], capsys)
    assert code == 2 and "Invalid value for '--fps'" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "polygon-failures", *FAST, "--no-figures"],
        ["plot-functions"],
        ["optimize", "--algorithm", "ga", "--scenario", "4", "--population", "4", "--iterations", "1", "--no-progress"],
        ["optimize", "--algorithm", "ga", "--scenario", "4", "--seeds", "2", "--population", "4", "--iterations", "1", "--no-progress"],
        ["reproduce", "--only", "action-functions"],
    ],
    ids=lambda a: " ".join(a[:1] + [x for x in a if x == "--seeds"]),
)
def test_uncreatable_out_exits_2_with_one_line(argv, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    out = blocker / "sub"
    code, _, err = run_main([*argv, "--out", str(out)], capsys)
    assert code == 2, err
    assert f"--out {out}: cannot create the directory" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    code, _, err = run_main([*argv, "--out", str(blocker)], capsys)
    assert code == 2 and f"--out {blocker}: exists and is not a directory" in err
    assert blocker.read_text() == "not a folder"


def test_parse_set_reads_toml_literals():
    got = parse_set(["gains.c1_alpha=7", "leader.velocity=[1, 0]", "simulation.integrator=euler", 'name="x y"', "flag=true", "x.y=1.5e-3"])
    assert got == {"gains.c1_alpha": 7, "leader.velocity": [1, 0], "simulation.integrator": "euler", "name": "x y", "flag": True, "x.y": 1.5e-3}
    for bad in ("=3", "a..b=1", "novalue"):
        with pytest.raises(BadInput):
            parse_set([bad])


def test_parse_seeds():
    assert parse_seeds(None, None) == []
    assert parse_seeds([2], "4:6") == [2, 4, 5]
    for bad in ("x:3", "3", "-1:2"):
        with pytest.raises(BadInput):
            parse_seeds(None, bad)


def test_progress_bar_only_for_long_tasks():
    import io

    from rich.console import Console

    from flockform.cli.progress import DelayedProgress

    for delay, expect_shown in ((3600.0, False), (0.0, True)):
        buf = io.StringIO()
        with DelayedProgress("sim", delay_s=delay, console=Console(file=buf, force_terminal=True, width=80)) as bar:
            for step in range(1, 4):
                bar(step, 3)
        assert bar.shown is expect_shown
        assert ("sim" in buf.getvalue()) is expect_shown
    with pytest.raises(ValueError, match="delay_s"):
        DelayedProgress("x", delay_s=-1)
    buf = io.StringIO()
    with DelayedProgress("study", delay_s=0.0, console=Console(file=buf, force_terminal=True, width=80), unit="seeds") as bar:
        bar(2, 5)
    assert "2/5 seeds" in buf.getvalue()


def test_keyboard_interrupt_exits_130_without_traceback(monkeypatch, capsys):
    import importlib

    app_module = importlib.import_module("flockform.cli.app")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(app_module, "app", interrupted)
    assert app_module.main(["scenarios"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "interrupted"


def test_a_folder_named_like_a_builtin_scenario_does_not_shadow_it(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "polygon-failures").mkdir()  # e.g. an earlier `--out polygon-failures`
    code, out, err = run_main(["config", "polygon-failures"], capsys)
    assert code == 0, err
    assert tomllib.loads(out)["name"] == "polygon-failures"


def test_help_imports_no_numerical_library():
    """`flockform --help` stays fast: NumPy, SciPy, numba, matplotlib and xarray load only when a command runs."""
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys\n"
        "from flockform.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "heavy = ('numpy', 'scipy', 'numba', 'matplotlib', 'xarray')\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & set(heavy)))\n"
    )
    src = str(Path(__file__).resolve().parents[2] / "src")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**__import__("os").environ, "PYTHONPATH": src}, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"
