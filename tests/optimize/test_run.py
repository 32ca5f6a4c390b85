"""One optimisation run: result.json, best.toml, checkpoints and resume after kill -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flockform.cli import main
from flockform.scenario.config import load_config
from flockform.metrics.formation import fitness_eq15
from flockform.optimize.run import load_checkpoint, make_spec, run_optimization
from flockform.scenario.runner import run_scenario

TINY = {"agents.n": 6, "simulation.t_final": 6.0, "optimize.heldout": 3}

#: A scenario file with an [optimize] table, slow enough per generation to be killed mid-run.
KILL_SCENARIO = """
name = "kill-test"
seed = 2
[simulation]
t_final = 10.0
integrator = "euler"
[agents]
n = 6
[optimize]
free = ["c1_alpha", "c2_alpha", "c1_gamma", "c2_gamma"]
population = 8
iterations = 15
heldout = 2
[optimize.bounds]
c1_alpha = [0.1, 10.0]
c2_alpha = [0.1, 10.0]
c1_gamma = [0.1, 10.0]
c2_gamma = [0.1, 10.0]
"""


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from flockform.cli import main; sys.exit(main(sys.argv[1:]))", *args]


def _comparable(run_dir: Path) -> dict:
    result = json.loads((run_dir / "result.json").read_text())
    for timing in ("elapsed_s", "compile_s", "worker"):  # wall-clock and process, not results
        result.pop(timing)
    return result | {"convergence": (run_dir / "convergence.csv").read_text(), "best_toml": (run_dir / "best.toml").read_text()}


@pytest.mark.parametrize("algorithm", ["ga", "pso", "gwo"])
def test_result_json_and_best_toml(tmp_path, algorithm):
    spec = make_spec(algorithm, "optimize-3", seed=5, population=6, iterations=3, overrides=TINY, kernel="numpy")
    result = run_optimization(spec, tmp_path)
    on_disk = json.loads((tmp_path / "result.json").read_text())
    for key in ("best_fitness", "best_params", "algorithm", "scenario", "seed", "iterations_done", "fitness_rule", "version", "config", "kernel"):
        assert key in on_disk
    assert (on_disk["algorithm"], on_disk["scenario"], on_disk["seed"], on_disk["iterations_done"]) == (algorithm, "optimize-3", 5, 3)
    assert sorted(on_disk["best_params"]) == sorted(["c1_alpha", "c2_alpha", "c1_gamma", "c2_gamma", "a", "b", "a_L", "b_L"])
    assert on_disk["best_params"]["a"] <= on_disk["best_params"]["b"]
    assert on_disk["best_fitness"] == result["best_fitness"] == min(result["history"])
    assert all(b <= a for a, b in zip(result["history"], result["history"][1:]))  # best so far never worsens
    # best.toml is a scenario `flockform run` accepts, and running it reproduces the cost
    cfg = load_config(tmp_path / "best.toml")
    assert cfg.gains.c1_alpha == on_disk["best_params"]["c1_alpha"] and cfg.shape.b == on_disk["best_params"]["b"]
    rerun = run_scenario(cfg)
    assert fitness_eq15(rerun.trajectory)[0] == pytest.approx(on_disk["best_fitness"], rel=1e-12)


def test_existing_run_is_not_overwritten_and_resume_checks_the_spec(tmp_path):
    spec = make_spec("gwo", "optimize-4", population=5, iterations=2, overrides=TINY, kernel="numpy")
    run_optimization(spec, tmp_path)
    with pytest.raises(ValueError, match="already holds a run"):
        run_optimization(spec, tmp_path)
    other = make_spec("gwo", "optimize-4", seed=9, population=5, iterations=2, overrides=TINY, kernel="numpy")
    with pytest.raises(ValueError, match="different run"):
        run_optimization(other, tmp_path, resume=True)
    with pytest.raises(ValueError, match="no checkpoint"):
        run_optimization(None, tmp_path / "missing", resume=True)


class _Stop(Exception):
    pass


@pytest.mark.parametrize("algorithm", ["ga", "pso", "gwo"])
def test_resume_in_process_equals_uninterrupted(tmp_path, algorithm):
    spec = make_spec(algorithm, "optimize-1", seed=3, population=6, iterations=6, overrides=TINY, kernel="numpy")
    run_optimization(spec, tmp_path / "full")

    def stop_after_three(done, total, best):
        if done == 3:
            raise _Stop

    with pytest.raises(_Stop):
        run_optimization(spec, tmp_path / "cut", progress=stop_after_three)
    assert len(load_checkpoint(tmp_path / "cut")["history"]) == 3
    run_optimization(None, tmp_path / "cut", resume=True)
    assert _comparable(tmp_path / "cut") == _comparable(tmp_path / "full")


def test_resume_after_kill_9_equals_uninterrupted(tmp_path):
    scenario = tmp_path / "kill.toml"
    scenario.write_text(KILL_SCENARIO)
    args = ["optimize", "--algorithm", "pso", "--scenario", str(scenario), "--seed", "4", "--kernel", "numpy", "--no-progress"]
    assert main([*args, "--out", str(tmp_path / "full")]) == 0

    cut = tmp_path / "cut"
    proc = subprocess.Popen(_cli(*args, "--out", str(cut)), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    done = 0
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (cut / "checkpoint.pkl").is_file():
            done = len(load_checkpoint(cut)["history"])
            if done >= 3:
                break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    killed_at = len(load_checkpoint(cut)["history"])
    assert 3 <= killed_at < 15, "the run must be killed mid-way"
    assert not (cut / "result.json").exists()

    assert main(["optimize", "--resume", str(cut), "--no-progress"]) == 0
    assert _comparable(cut) == _comparable(tmp_path / "full")


def test_background_checkpoint_writer_keeps_order_and_reports_a_failed_write(tmp_path):
    from flockform.optimize.run import _BackgroundWriter

    target = tmp_path / "checkpoint.pkl"
    with _BackgroundWriter(target) as writer:
        for k in range(5):
            writer.submit(f"version {k}".encode())
    assert target.read_bytes() == b"version 4"
    missing = tmp_path / "no-such-folder" / "sub"
    missing.parent.write_text("a file, not a folder")
    with pytest.raises(OSError):
        with _BackgroundWriter(missing) as writer:
            writer.submit(b"x")
