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
