"""Independent optimisation runs as tasks: in-process, joblib, or Dask.

A task is a whole optimisation run (:func:`run_task`), never a single
simulation. Tasks run in-process (default), on local cores through joblib
(``jobs > 1``), on a local Dask cluster (``workers``) or on an existing Dask
cluster (``scheduler``). Each task writes its own run directory, so a killed
batch of tasks resumes task by task.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Sequence

from .run import CHECKPOINT, Progress, RunSpec, run_optimization
from ..errors import InputError

__all__ = ["check_distribution", "run_task", "run_tasks"]


def run_task(spec: RunSpec, run_dir: str, resume: bool = False, progress: Progress | None = None, kernel_threads: int | None = None) -> dict:
    """One whole run as a task: resume it when ``resume`` and a checkpoint exists, else start it.

    ``kernel_threads`` caps the threads of the compiled kernel in this
    process, so that several tasks sharing a machine do not oversubscribe it.

    Parameters
    ----------
    spec : RunSpec
    run_dir : str
    resume : bool, optional
    progress : Progress, optional
    kernel_threads : int, optional
    """
    if kernel_threads is not None:
        import numba

        numba.set_num_threads(max(1, min(int(kernel_threads), numba.config.NUMBA_NUM_THREADS)))
    resume = resume and (Path(run_dir) / CHECKPOINT).is_file()
    return run_optimization(spec, run_dir, resume=resume, progress=progress)


def _threads_per_task(n_tasks_at_once: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(1, n_tasks_at_once))


def check_distribution(jobs: int = 1, workers: int | None = None, scheduler: str | None = None) -> None:
    """Raise ``ValueError`` naming the option when ``jobs``/``workers``/``scheduler`` of :func:`run_tasks` are invalid.

    Parameters
    ----------
    jobs : int, optional
    workers : int, optional
    scheduler : str, optional
    """
    if workers is not None and scheduler is not None:
        raise InputError("give --workers or --scheduler, not both")
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be >= 1; got {workers}")
    if jobs == 0 or jobs < -1:
        raise InputError(f"--jobs must be >= 1 or -1 (all cores); got {jobs}")


def connect_scheduler(address: str, timeout_s: float = 10.0):
    """A Dask client of the scheduler at ``address``; an unreachable one raises a one-line ``ValueError``."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError("--workers/--scheduler need Dask: pip install 'flockform[dask]'") from None
    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"--scheduler {address}: cannot reach a Dask scheduler within {timeout_s:g} s ({reason})") from None


def run_tasks(
    specs: Sequence[RunSpec],
    out_root: str | Path,
    *,
    resume: bool = False,
    jobs: int = 1,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Run every spec as a task, each in ``out_root/<label>``; results in the order of ``specs``.

    Parameters
    ----------
    specs : sequence of RunSpec
        The runs to do.
    out_root : str or Path
        Each run writes its folder under it.
    resume : bool, optional
        Continue runs from their checkpoints.
    jobs : int
        Local processes through joblib; 1 (default) runs in this process.
    workers : int, optional
        Start a local Dask cluster of this many worker processes (one task at
        a time each; the compiled kernel gets ``cpu_count // workers`` threads).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``). Workers
        must have flockform installed and see ``out_root``.
    on_done : callable, optional
        Called with each result as it finishes.
    """
    check_distribution(jobs, workers, scheduler)
    root = Path(out_root)
    root.mkdir(parents=True, exist_ok=True)
    dirs = [str(root / s.label) for s in specs]
    if workers is not None or scheduler is not None:
        return _run_dask(specs, dirs, resume, workers, scheduler, on_done)
    if jobs == 1:
        results = []
        for spec, d in zip(specs, dirs):
            results.append(run_task(spec, d, resume))
            if on_done is not None:
                on_done(results[-1])
        return results
    from joblib import Parallel, delayed

    n_procs = (os.cpu_count() or 1) if jobs == -1 else jobs
    threads = _threads_per_task(n_procs)
    results = Parallel(n_jobs=jobs)(delayed(run_task)(s, d, resume, None, threads) for s, d in zip(specs, dirs))
    if on_done is not None:
        for r in results:
            on_done(r)
    return list(results)


def _run_dask(specs, dirs, resume, workers, scheduler, on_done) -> list[dict]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError("--workers/--scheduler need Dask: pip install 'flockform[dask]'") from None
    cluster, threads = None, None
    if scheduler is not None:
        client = connect_scheduler(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        threads = _threads_per_task(workers)
    try:
        n = len(specs)
        futures = client.map(run_task, list(specs), dirs, [resume] * n, [None] * n, [threads] * n, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[dict | None] = [None] * len(specs)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            if on_done is not None:
                on_done(results[index[fut.key]])
        return results  # type: ignore[return-value]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
