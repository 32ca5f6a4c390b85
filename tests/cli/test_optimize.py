"""``flockform optimize``: a run writes result.json and best.toml; bad arguments exit 2."""

from __future__ import annotations

import json

import pytest

from flockform.cli import main

SCENARIO = """
name = "cli-test"
[simulation]
t_final = 4.0
[agents]
n = 5
[optimize]
free = ["c1_gamma", "c2_gamma"]
population = 5
iterations = 2
heldout = 2
[optimize.bounds]
c1_gamma = [0.1, 10.0]
c2_gamma = [0.1, 10.0]
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    return str(path)


def test_run_writes_result_and_snippet(tmp_path, scenario, capsys):
    out = tmp_path / "run"
    code = main(["optimize", "--algorithm", "gwo", "--scenario", scenario, "--seed", "3", "--iterations", "3", "--starts", "2", "--out", str(out), "--kernel", "numpy"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    result = json.loads((out / "result.json").read_text())
    assert printed["best_fitness"] == result["best_fitness"]
    assert (result["algorithm"], result["scenario"], result["seed"], result["iterations_done"]) == ("gwo", "cli-test", 3, 3)
    assert set(result["best_params"]) == {"c1_gamma", "c2_gamma"}
    assert result["tuning_seeds"] == [0, 1] and "mean over 2 starts" in result["fitness_rule"]
    assert "[gains]" in (out / "best.toml").read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--algorithm", "de", "--scenario", "1"], "--algorithm must be one of"),
        (["--algorithm", "ga", "--scenario", "5"], "--scenario must be 1, 2, 3, 4"),
        (["--algorithm", "ga", "--scenario", "missing.toml"], "no such file"),
        (["--algorithm", "ga"], "--scenario is required"),
        (["--algorithm", "ga", "--scenario", "1", "--population", "3"], "--population must be >= 4"),
        (["--algorithm", "ga", "--scenario", "1", "--iterations", "0"], "--iterations must be >= 1"),
        (["--algorithm", "ga", "--scenario", "1", "--seed", "-1"], "--seed must be >= 0"),
        (["--algorithm", "ga", "--scenario", "1", "--starts", "0"], "--starts must be >= 1"),
        (["--algorithm", "ga", "--scenario", "1", "--kernel", "gpu"], "--kernel must be one of"),
        (["--algorithm", "ga", "--scenario", "1", "--workers", "2"], "add one of them"),
        (["--algorithm", "ga", "--scenario", "1", "--seeds", "0"], "--seeds must be >= 1"),
        (["--seeds", "2", "--scenario", "1"], "--algorithm must be one of"),
        (["--table1", "--algorithm", "ga"], "drop --algorithm"),
        (["--resume", "nowhere"], "no checkpoint"),
        (["--algorithm", "ga", "--scenario", "1", "--population", "x"], "--population"),
        (["--bogus"], "bogus"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, message, capsys):
    assert main(["optimize", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_bad_optimize_table_in_a_scenario_file_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(SCENARIO.replace("c2_gamma = [0.1, 10.0]", "c2_gamma = [3.0, 1.0]"))
    assert main(["optimize", "--algorithm", "ga", "--scenario", str(path)]) == 2
    assert "optimize.bounds.c2_gamma" in capsys.readouterr().err


def test_seed_study_runs_each_seed_as_a_task_and_resumes(tmp_path, scenario, capsys):
    out = tmp_path / "study"
    args = ["optimize", "--algorithm", "pso", "--scenario", scenario, "--seeds", "2", "--seed", "4", "--kernel", "numpy", "--no-progress"]
    assert main([*args, "--out", str(out)]) == 0
    rows = (out / "seeds.csv").read_text().splitlines()
    assert rows[0].startswith("seed,best_fitness") and [r.split(",")[0] for r in rows[1:]] == ["4", "5"]
    costs = [json.loads((out / f"seed{s}" / "result.json").read_text())["best_fitness"] for s in (4, 5)]
    assert "--seeds 2" in (out / "seeds.md").read_text() and (out / "convergence.png").is_file()
    assert main([*args, "--out", str(out)]) == 2  # will not overwrite
    assert "already holds" in capsys.readouterr().err
    assert main([*args, "--resume", str(out)]) == 0  # finished runs are re-finalised, unchanged
    assert [json.loads((out / f"seed{s}" / "result.json").read_text())["best_fitness"] for s in (4, 5)] == costs


def test_help_shows_the_optimize_table_name(capsys):
    """Rich markup must not swallow ``[optimize]`` in the --scenario help."""
    assert main(["optimize", "--help"]) == 0
    out = capsys.readouterr().out
    assert "[optimize]" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--table1", "--jobs", "0"], "--jobs must be >= 1 or -1 (all cores); got 0"),
        (["--algorithm", "ga", "--scenario", "4", "--seeds", "2", "--workers", "0"], "--workers must be >= 1; got 0"),
        (["--algorithm", "ga", "--scenario", "4", "--seeds", "2", "--workers", "2", "--scheduler", "tcp://x:1"], "give --workers or --scheduler, not both"),
    ],
)
def test_bad_distribution_is_rejected_before_anything_starts(args, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["optimize", *args, "--population", "4", "--iterations", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("content, message", [(b"junk", "is not a readable checkpoint"), (b"", "is not a readable checkpoint (EOFError"), (b"\x80\x04K\x01.", "is not a flockform optimisation checkpoint")])
def test_resume_from_a_damaged_checkpoint_exits_2(content, message, tmp_path, capsys):
    (tmp_path / "checkpoint.pkl").write_bytes(content)
    assert main(["optimize", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"--resume: {tmp_path / 'checkpoint.pkl'} {message}" in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
