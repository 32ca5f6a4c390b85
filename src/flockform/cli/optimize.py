"""``flockform optimize``: tune the gains with GA, PSO or GWO (Sec. II-F, Table 1)."""

from __future__ import annotations

import json
import shlex
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ..io.atomic import ensure_dir
from ..optimize import KERNELS
from .app import BadInput, app

__all__ = ["optimize"]

_ALGORITHMS = ("ga", "pso", "gwo")

def _scenario(value: str) -> str:
    from ..optimize.table1 import SCENARIOS

    if value in {str(k) for k in SCENARIOS}:
        return SCENARIOS[int(value)]
    if value.endswith(".toml"):
        if not Path(value).is_file():
            raise BadInput(f"--scenario: no such file {value}")
        return value
    raise BadInput(f"--scenario must be 1, 2, 3, 4 or a scenario TOML file with an [optimize] table; got {value!r}")


@contextmanager
def _bars(enabled: bool) -> Iterator[Progress | None]:
    if not enabled:
        yield None
        return
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("best {task.fields[best]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=Console(stderr=True), transient=False) as bars:
        yield bars


def _tracker(bars: Progress | None, label: str, total: int):
    if bars is None:
        return None
    task = bars.add_task(label, total=total, best="–")
    return lambda done, total_, best: bars.update(task, completed=done, best=f"{best:.6g}")


@app.command("optimize")
def optimize(
    algorithm: Optional[str] = typer.Option(None, "--algorithm", help="ga, pso or gwo"),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Table 1 scenario 1-4 (reading 10, docs/readings.md), or a TOML file with an \\[optimize] table"),
    population: Optional[int] = typer.Option(None, "--population", help="population size (default: the scenario's, 30)"),
    iterations: Optional[int] = typer.Option(None, "--iterations", help="generations (default: the scenario's, 500)"),
    seed: int = typer.Option(0, "--seed", help="seed of the optimiser's random generator, >= 0"),
    starts: Optional[int] = typer.Option(None, "--starts", help="robust mode: average eq. 15 over K random starts (default: the scenario's, 1)"),
    out: Optional[Path] = typer.Option(None, "--out", help="run directory (default runs/optimize/<label> or runs/table1)"),
    resume: Optional[Path] = typer.Option(None, "--resume", help="continue the run (or table) in this directory from its checkpoint"),
    table1: bool = typer.Option(False, "--table1", help="run all twelve Table 1 runs and write table1.md/.csv and convergence.png"),
    seeds: Optional[int] = typer.Option(None, "--seeds", help="seed study: run optimiser seeds --seed … --seed+N-1 as tasks; writes seeds.md/.csv"),
    jobs: int = typer.Option(1, "--jobs", help="with --table1/--seeds: local joblib processes (1 = in-process, -1 = all cores)"),
    workers: Optional[int] = typer.Option(None, "--workers", help="with --table1/--seeds: start a local Dask cluster of N workers"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="with --table1/--seeds: address of an existing Dask scheduler"),
    kernel: str = typer.Option("auto", "--kernel", help=f"simulation loop: {' | '.join(KERNELS)} (numpy = the reference engine, fused = the compiled loop, auto = fused when numba is installed)"),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="show a progress bar with the best fitness so far"),
) -> None:
    """Minimise eq. 15 over a scenario's free parameters; write result.json and best.toml."""
    if kernel not in KERNELS:
        raise BadInput(f"--kernel must be one of {', '.join(KERNELS)}; got {kernel!r}")
    if seed < 0:
        raise BadInput(f"--seed must be >= 0; got {seed}")
    if population is not None and population < 4:
        raise BadInput(f"--population must be >= 4; got {population}")
    if iterations is not None and iterations < 1:
        raise BadInput(f"--iterations must be >= 1; got {iterations}")
    if starts is not None and starts < 1:
        raise BadInput(f"--starts must be >= 1; got {starts}")
    overrides = {} if starts is None else {"optimize.starts": starts}
    if seeds is not None and seeds < 1:
        raise BadInput(f"--seeds must be >= 1; got {seeds}")
    batch = table1 or seeds is not None
    if not batch and (workers is not None or scheduler is not None or jobs != 1):
        raise BadInput("--jobs, --workers and --scheduler distribute the runs of --table1 or --seeds; add one of them")
    if resume is not None and out is not None and Path(out) != Path(resume):
        raise BadInput("--resume DIR continues in DIR; do not give a different --out")
    if not batch:
        _single(algorithm, scenario, population, iterations, overrides, seed, out, resume, kernel, progress)
        return
    from ..optimize.study import seed_specs, write_seed_study
    from ..optimize.table1 import table1_specs, write_table1

    options = {"--population": population, "--iterations": iterations, "--starts": starts}
    if table1:
        if algorithm is not None or scenario is not None or seeds is not None:
            raise BadInput("--table1 runs every algorithm and scenario; drop --algorithm/--scenario/--seeds")
        root = Path(resume or out or Path("runs/table1"))
        specs = table1_specs(seed=seed, population=population, iterations=iterations, overrides=overrides, kernel=kernel)
        command, write = "flockform optimize --table1", write_table1
    else:
        if algorithm not in _ALGORITHMS:
            raise BadInput(f"--algorithm must be one of {', '.join(_ALGORITHMS)}; got {algorithm!r}")
        if scenario is None:
            raise BadInput("--scenario is required (1, 2, 3, 4 or a TOML file)")
        specs = seed_specs(algorithm, _scenario(scenario), seed=seed, n_seeds=seeds, population=population, iterations=iterations, overrides=overrides, kernel=kernel)
        root = Path(resume or out or Path("runs/optimize") / f"{algorithm}-{specs[0].scenario.name}-seeds")
        command, write = f"flockform optimize --algorithm {algorithm} --scenario {shlex.quote(scenario)} --seeds {seeds}", write_seed_study
    command += f" --out {shlex.quote(str(root))} --seed {seed}" + "".join(f" {k} {v}" for k, v in options.items() if v is not None)
    results = _batch(specs, root, resume is not None, jobs, workers, scheduler, progress)
    paths = write(results, root, command=command)
    typer.echo(json.dumps({k: str(v) for k, v in paths.items()}, indent=2))


def _single(algorithm, scenario, population, iterations, overrides, seed, out, resume, kernel, progress) -> None:
    from ..optimize.run import CHECKPOINT, RunSpec, load_checkpoint, make_spec, run_optimization

    if resume is not None:
        if algorithm is not None or scenario is not None:
            raise BadInput("--resume DIR takes the run's settings from its checkpoint; drop --algorithm/--scenario")
        run_dir = Path(resume)
        saved = RunSpec(**load_checkpoint(run_dir)["spec"])
        spec, label, total = None, saved.label, saved.scenario.optimize.iterations
    else:
        if algorithm not in _ALGORITHMS:
            raise BadInput(f"--algorithm must be one of {', '.join(_ALGORITHMS)}; got {algorithm!r}")
        if scenario is None:
            raise BadInput("--scenario is required (1, 2, 3, 4 or a TOML file)")
        spec = make_spec(algorithm, _scenario(scenario), seed=seed, population=population, iterations=iterations, overrides=overrides, kernel=kernel)
        label, total = spec.label, spec.scenario.optimize.iterations
        run_dir = Path(out) if out is not None else Path("runs/optimize") / label
        if (run_dir / CHECKPOINT).exists():
            raise BadInput(f"{run_dir} already holds a run; pass --resume {run_dir} to continue it or choose another --out")
        ensure_dir(run_dir, "--out")
    with _bars(progress) as bars:
        result = run_optimization(spec, run_dir, resume=resume is not None, progress=_tracker(bars, label, total))
    summary = {k: result[k] for k in ("best_fitness", "best_params", "algorithm", "scenario", "seed", "iterations_done")}
    typer.echo(json.dumps(summary | {"run_dir": str(run_dir), "heldout_success_rate": result["heldout"]["success_rate"]}, indent=2))


def _batch(specs, root: Path, resume: bool, jobs, workers, scheduler, progress) -> list[dict]:
    """Run independent specs as tasks, each in ``root/<label>``, with progress bars."""
    from ..optimize.run import CHECKPOINT
    from ..optimize.tasks import check_distribution, connect_scheduler, run_task, run_tasks

    check_distribution(jobs, workers, scheduler)
    if not resume and any((root / s.label / CHECKPOINT).exists() for s in specs):
        raise BadInput(f"{root} already holds these runs; pass --resume {root} to continue them or choose another --out")
    if scheduler is not None:  # reachable before --out is created
        connect_scheduler(scheduler).close()
    ensure_dir(root, "--out")
    with _bars(progress) as bars:
        if jobs == 1 and workers is None and scheduler is None:
            return [run_task(s, str(root / s.label), resume, progress=_tracker(bars, s.label, s.scenario.optimize.iterations)) for s in specs]
        task = bars.add_task("runs", total=len(specs), best="–") if bars is not None else None

        def done(result):
            if bars is not None:
                bars.update(task, advance=1, best=f"{result['label']} {result['best_fitness']:.6g}")

        return run_tasks(specs, root, resume=resume, jobs=jobs, workers=workers, scheduler=scheduler, on_done=done)
