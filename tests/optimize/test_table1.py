"""Table 1 as tasks: the twelve specs, the table writer, joblib and a Dask LocalCluster."""

from __future__ import annotations

import csv

import pytest

from flockform.optimize.table1 import PAPER_TABLE1, table1_specs, write_table1
from flockform.optimize.tasks import run_tasks

TINY = {"agents.n": 5, "simulation.t_final": 3.0, "optimize.heldout": 2}


def test_twelve_specs_in_the_papers_order():
    specs = table1_specs(population=6, iterations=2, overrides=TINY)
    assert [s.label for s in specs] == [f"{a}-s{n}" for a in ("gwo", "pso", "ga") for n in (1, 2, 3, 4)]
    assert [len(s.scenario.optimize.free) for s in specs[:4]] == [11, 7, 8, 4]
    assert {(s.algorithm, int(s.scenario.name[-1])) for s in specs} == set(PAPER_TABLE1)


def test_table_files_hold_every_run_beside_the_paper(tmp_path):
    specs = table1_specs(population=5, iterations=2, overrides=TINY, kernel="numpy")
    results = run_tasks(specs, tmp_path)
    paths = write_table1(results, tmp_path, command="flockform optimize --table1")
    with paths["csv"].open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 12
    for row, r in zip(rows, results):
        n_paper, cost_paper = PAPER_TABLE1[(r["algorithm"], int(r["scenario"][-1]))]
        assert float(row["cost_paper"]) == cost_paper and int(row["n_parameters_paper"]) == n_paper
        assert float(row["cost"]) == r["best_fitness"]
    md = paths["markdown"].read_text()
    assert md.count("\n| GWO |") == 4 and "flockform optimize --table1" in md and "adjacency=shortest" in md
    assert paths["figure"].stat().st_size > 1000


def test_joblib_processes_give_the_in_process_results(tmp_path):
    specs = table1_specs(population=5, iterations=2, overrides=TINY, kernel="numpy")[:2]
    serial = run_tasks(specs, tmp_path / "serial")
    parallel = run_tasks(specs, tmp_path / "joblib", jobs=2)
    assert [r["best_fitness"] for r in parallel] == [r["best_fitness"] for r in serial]


def test_dask_local_cluster_runs_two_tasks(tmp_path):
    pytest.importorskip("dask.distributed", reason="Dask is an optional extra: pip install 'flockform[dask]'")
    specs = table1_specs(population=5, iterations=2, overrides=TINY, kernel="numpy")[:2]
    serial = run_tasks(specs, tmp_path / "serial")
    done = []
    dask = run_tasks(specs, tmp_path / "dask", workers=2, on_done=done.append)
    assert [r["label"] for r in dask] == ["gwo-s1", "gwo-s2"] and len(done) == 2
    assert [r["best_fitness"] for r in dask] == [r["best_fitness"] for r in serial]
    assert all((tmp_path / "dask" / r["label"] / "result.json").is_file() for r in dask)


def test_bad_distribution_arguments(tmp_path):
    specs = table1_specs(population=5, iterations=1, overrides=TINY)[:1]
    with pytest.raises(ValueError, match="not both"):
        run_tasks(specs, tmp_path, workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="--workers must be >= 1"):
        run_tasks(specs, tmp_path, workers=0)
    with pytest.raises(ValueError, match="--jobs"):
        run_tasks(specs, tmp_path, jobs=0)


def _result(algorithm: str, scenario: int, elapsed: float, compile_s: float | None, worker: str | None) -> dict:
    r = {
        "algorithm": algorithm, "scenario": f"optimize-{scenario}", "n_parameters": 4, "best_fitness": 0.5,
        "heldout": {"success_rate": 1.0, "fitness_median": 0.5}, "population": 5, "iterations_done": 2, "iterations": 2,
        "seed": 0, "elapsed_s": elapsed, "kernel": "fused", "fitness_rule": "final", "integrator": "euler",
        "tuning_seeds": [0], "history": [1.0, 0.5],
    }
    if compile_s is not None:
        r |= {"compile_s": compile_s, "worker": worker}
    return r


def test_compile_time_is_its_own_column_and_summed_per_worker(tmp_path):
    results = [
        _result("gwo", 1, 10.0, 31.25, "host:11"),
        _result("gwo", 2, 12.0, 0.05, "host:11"),
        _result("gwo", 3, 9.0, 28.5, "host:12"),
        _result("gwo", 4, 8.0, 0.25, "host:12"),
    ]
    md = write_table1(results, tmp_path)["markdown"].read_text()
    rows = [line for line in md.splitlines() if line.startswith("| GWO |")]
    # Time then Compile, the last two cells of each row
    assert [row.split("|")[-3:-1] for row in rows] == [[" 10.0 ", " 31.2 "], [" 12.0 ", " 0.1 "], [" 9.0 ", " 28.5 "], [" 8.0 ", " 0.2 "]]
    assert "| Time (s) | Compile (s) |" in md
    # per worker: 31.25 + 0.05 = 31.3, 28.5 + 0.25 = 28.75 (rounds to 28.8), total 60.05
    assert "Compile per worker: host:11 31.3 s, host:12 28.8 s; total 60.0 s." in md
    with (tmp_path / "table1.csv").open(newline="") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert [float(r["compile_s"]) for r in csv_rows] == [31.25, 0.05, 28.5, 0.25]
    assert [float(r["elapsed_s"]) for r in csv_rows] == [10.0, 12.0, 9.0, 8.0]


def test_results_written_before_compile_was_recorded_show_a_dash(tmp_path):
    md = write_table1([_result("pso", 1, 10.0, None, None)], tmp_path)["markdown"].read_text()
    assert md.splitlines()[[i for i, line in enumerate(md.splitlines()) if line.startswith("| PSO |")][0]].endswith("| 10.0 | – |")
    assert "Compile per worker" not in md


def test_every_task_records_its_compile_time_and_worker(tmp_path):
    specs = table1_specs(population=5, iterations=1, overrides=TINY, kernel="fused")[:2]
    results = run_tasks(specs, tmp_path)
    assert all(r["compile_s"] >= 0 and r["worker"].rsplit(":", 1)[1].isdigit() for r in results)
    assert results[0]["worker"] == results[1]["worker"]  # one process ran both
