"""One optimisation run with a checkpoint after every generation, resumable after ``kill -9``.

A run directory holds:

``checkpoint.pkl``
    the pymoo algorithm object (population, optimum, its ``numpy`` Generator
    and the problem) and the convergence history, pickled after every
    generation and written atomically (temp file in the same folder,
    ``fsync``, ``os.replace``). Resuming restores the generator state with the
    rest, so the resumed run draws the same numbers as an uninterrupted one
    and ends with the same result (``tests/optimize/test_run.py``).
``result.json``
    ``best_fitness``, ``best_params`` (name → value), ``algorithm``,
    ``scenario``, ``seed``, ``iterations_done``, the fitness rule, the kernel,
    the held-out success rate, the full configuration and the version;
    ``elapsed_s`` (the optimiser's generations), ``compile_s`` (the kernel
    warm-up before them, :meth:`~flockform.optimize.problem.FormationProblem.warm_up`)
    and ``worker`` (``host:pid`` of the process that finished the run).
``convergence.csv``
    best fitness so far after every generation.
``best.toml``
    the scenario with the best gains, a file ``flockform run`` accepts.
"""

from __future__ import annotations

import csv
import importlib
import io
import json
import os
import pickle
import socket
import sys
import time
import types
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import tomli_w

from ..version import __version__
from ..scenario.config import parse_config
from ..io.atomic import atomic_write_bytes
from ..io.rundir import drop_none
from ..scenario.builtin import resolve_config
from .algorithms import ALGORITHMS, make_algorithm
from .problem import KERNELS, FormationProblem
from ..errors import InputError

__all__ = ["RunSpec", "make_spec", "run_optimization", "load_checkpoint", "atomic_write", "atomic_write_csv", "CHECKPOINT", "RESULT"]

CHECKPOINT = "checkpoint.pkl"
RESULT = "result.json"

#: ``progress(iterations_done, iterations, best_fitness)`` after every generation.
Progress = Callable[[int, int, float], None]


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a run; a plain, picklable task description.

    Attributes
    ----------
    algorithm : {"ga", "pso", "gwo"}
    config : dict
        The fully resolved scenario (``ScenarioConfig.model_dump(mode="json")``)
        with its ``optimize`` table; carried whole so that remote workers need
        no scenario files.
    seed : int
        Seed of the optimiser's random generator.
    kernel : {"auto", "numpy", "fused"}
    label : str
        Name used for the run directory and in tables.
    """

    algorithm: str
    config: dict = field(repr=False)
    seed: int = 0
    kernel: str = "auto"
    label: str = ""

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise InputError(f"algorithm must be one of {ALGORITHMS}; got {self.algorithm!r}")
        if self.kernel not in KERNELS:
            raise InputError(f"kernel must be one of {KERNELS}; got {self.kernel!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise InputError(f"seed must be an integer >= 0; got {self.seed!r}")
        if parse_config(self.config).optimize is None:
            raise InputError("the scenario has no [optimize] table")

    @property
    def scenario(self):
        """The validated :class:`~flockform.scenario.config.ScenarioConfig`."""
        return parse_config(self.config)


def make_spec(
    algorithm: str,
    scenario: str | Path,
    *,
    seed: int = 0,
    population: int | None = None,
    iterations: int | None = None,
    overrides: dict[str, Any] | None = None,
    kernel: str = "auto",
    label: str | None = None,
) -> RunSpec:
    """Build a :class:`RunSpec` from a scenario name or TOML path.

    ``population`` and ``iterations`` override the scenario's ``[optimize]``
    values; ``overrides`` are further dotted keys (``"agents.n": 8``).

    Parameters
    ----------
    algorithm : str
    scenario : str | Path
    seed : int, optional
    population : int, optional
    iterations : int, optional
    overrides : dict[str, Any], optional
    kernel : str, optional
    label : str, optional
    """
    extra = dict(overrides or {})
    if population is not None:
        extra["optimize.population"] = int(population)
    if iterations is not None:
        extra["optimize.iterations"] = int(iterations)
    cfg = resolve_config(scenario, extra)
    if cfg.optimize is None:
        raise InputError(f"scenario {cfg.name!r} has no [optimize] table; built-in ones are optimize-1 … optimize-4")
    return RunSpec(algorithm, cfg.model_dump(mode="json"), int(seed), kernel, label or f"{algorithm}-{cfg.name}-seed{seed}")


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (:func:`flockform.io.atomic.atomic_write_bytes`).

    Temp file in the same folder, fsync, ``os.replace``; the temp file is removed
    if the write fails.

    Parameters
    ----------
    path : Path
    data : bytes
    """
    atomic_write_bytes(path, data)


def atomic_write_csv(path: Path, rows: list[dict]) -> None:
    """Write dict rows (keys of the first row as the header) as CSV, atomically.

    Parameters
    ----------
    path : Path
    rows : list[dict]
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write(path, buf.getvalue().encode())


def _module_attribute(module: str, name: str) -> Any:
    return getattr(importlib.import_module(module), name)


class _CheckpointPickler(pickle.Pickler):
    """Pickler that also stores decorated module-level functions by reference.

    pymoo wraps some module functions (e.g. the GA's tournament comparison) in a
    closure without ``functools.wraps``; plain pickle cannot name them. They are
    stored as ``(module, name)`` of the function they wrap when the module
    attribute of that name is the wrapper itself.
    """

    def reducer_override(self, obj):
        if isinstance(obj, types.FunctionType) and "<locals>" in obj.__qualname__ and obj.__closure__:
            for cell in obj.__closure__:
                inner = cell.cell_contents
                module = getattr(inner, "__module__", None)
                name = getattr(inner, "__name__", None)
                if module and name and getattr(sys.modules.get(module), name, None) is obj:
                    return _module_attribute, (module, name)
        return NotImplemented


def _dumps(obj: Any) -> bytes:
    buf = io.BytesIO()
    _CheckpointPickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def load_checkpoint(run_dir: str | Path) -> dict:
    """The checkpoint of ``run_dir``: ``spec``, ``algorithm``, ``history``, ``version``.

    Parameters
    ----------
    run_dir : str | Path
    """
    path = Path(run_dir) / CHECKPOINT
    if not path.is_file():
        raise InputError(f"--resume: no checkpoint {path}")
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except Exception as err:  # noqa: BLE001 - unpickling a damaged file can raise almost any exception
        raise InputError(f"--resume: {path} is not a readable checkpoint ({type(err).__name__}: {err})") from None
    if not isinstance(state, dict) or "spec" not in state:
        raise InputError(f"--resume: {path} is not a flockform optimisation checkpoint")
    return state


class _BackgroundWriter:
    """Write successive versions of one file atomically on a background thread, in order.

    :meth:`submit` waits for the previous write, then hands the next
    (:func:`atomic_write`, with its ``fsync``) to one writer thread that lives
    as long as the ``with`` block (a :class:`concurrent.futures.ThreadPoolExecutor`
    of one worker: no thread is started per write), so the caller computes
    while the disk works. Leaving the ``with`` block waits for the last write;
    a failed write raises there, or at the next :meth:`submit`.

    Parameters
    ----------
    path : Path
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._pool: ThreadPoolExecutor | None = None
        self._pending: Future | None = None

    def wait(self) -> None:
        """Block until the pending write is done; raise its error if it failed."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def submit(self, data: bytes) -> None:
        """Write ``data`` to the file once the previous write is done, without waiting for this one."""
        self.wait()
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flockform-checkpoint")
        self._pending = self._pool.submit(atomic_write, self.path, data)

    def __enter__(self) -> "_BackgroundWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.wait()
                return
            try:
                self.wait()
            except Exception:  # noqa: BLE001 - the exception already propagating is the one to report
                pass
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None


def _fresh(spec: RunSpec) -> dict:
    cfg = spec.scenario
    problem = FormationProblem(cfg, kernel=spec.kernel)
    algorithm = make_algorithm(spec.algorithm, cfg.optimize.population, cfg.optimize.iterations)
    algorithm.setup(problem, termination=("n_gen", cfg.optimize.iterations), seed=spec.seed, verbose=False)
    return {"spec": asdict(spec), "algorithm": algorithm, "history": [], "elapsed_s": 0.0, "compile_s": 0.0, "version": __version__}


def run_optimization(spec: RunSpec | None, out_dir: str | Path, *, resume: bool = False, progress: Progress | None = None) -> dict:
    """Run (or resume) one optimisation and write its run directory.

    Parameters
    ----------
    spec : RunSpec or None
        What to run; ``None`` with ``resume=True`` takes it from the checkpoint.
    out_dir : path
        Run directory (created).
    resume : bool
        Continue from ``out_dir/checkpoint.pkl``. A run that finished is
        re-finalised, with the same result.
    progress : callable, optional
        ``progress(iterations_done, iterations, best_fitness)``.

    Returns
    -------
    dict
        The content of ``result.json`` plus ``history`` (best fitness per generation).
    """
    out = Path(out_dir)
    if resume:
        state = load_checkpoint(out)
        if spec is not None and asdict(spec) != state["spec"]:
            raise InputError(f"--resume: {out} holds a different run ({state['spec']['label']})")
        spec = RunSpec(**state["spec"])
    else:
        if spec is None:
            raise InputError("a RunSpec is needed unless resuming")
        if (out / CHECKPOINT).exists():
            raise InputError(f"{out} already holds a run; pass --resume {out} to continue it or choose another --out")
        out.mkdir(parents=True, exist_ok=True)
        state = _fresh(spec)
    algorithm, history = state["algorithm"], state["history"]
    total = spec.scenario.optimize.iterations
    if algorithm.has_next():
        # The JIT compile (once per process) is timed apart from the generations.
        state["compile_s"] = state.get("compile_s", 0.0) + algorithm.problem.warm_up()
    with _BackgroundWriter(out / CHECKPOINT) as writer:
        while algorithm.has_next():
            t0 = time.perf_counter()
            algorithm.next()
            state["elapsed_s"] += time.perf_counter() - t0
            history.append(float(algorithm.opt[0].F[0]))
            writer.submit(_dumps(state))
            if progress is not None:
                progress(len(history), total, history[-1])
    return _finalise(spec, algorithm, history, state["elapsed_s"], state.get("compile_s", 0.0), out)


def _finalise(spec: RunSpec, algorithm, history: list[float], elapsed: float, compile_s: float, out: Path) -> dict:
    problem: FormationProblem = algorithm.problem
    cfg = spec.scenario
    x_best = np.asarray(algorithm.opt[0].X, dtype=float)
    best = problem.decode(x_best[None, :])[0]
    flat = {**best.gains.model_dump(), **best.shape.model_dump()}
    result = {
        "best_fitness": float(algorithm.opt[0].F[0]),
        "best_params": {n: flat[n] for n in problem.names},
        "algorithm": spec.algorithm,
        "scenario": cfg.name,
        "seed": spec.seed,
        "iterations_done": len(history),
        "iterations": cfg.optimize.iterations,
        "population": cfg.optimize.population,
        "n_parameters": len(problem.names),
        "fitness_rule": cfg.optimize.fitness_rule,
        "integrator": cfg.simulation.integrator,
        "tuning_seeds": problem.tuning_seeds,
        "heldout": problem.heldout_report(x_best),
        "kernel": problem.kernel,
        "elapsed_s": round(elapsed, 3),
        "compile_s": round(compile_s, 3),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "label": spec.label,
        "version": __version__,
        "config": spec.config,
    }
    atomic_write(out / RESULT, (json.dumps(result, indent=2) + "\n").encode())
    atomic_write_csv(out / "convergence.csv", [{"iteration": i + 1, "best_fitness": repr(f)} for i, f in enumerate(history)])
    atomic_write(out / "best.toml", best_scenario_toml(spec, best, result["best_fitness"]).encode())
    return result | {"history": list(history)}


def _drop_none(value: Any) -> Any:
    """``value`` without the ``None`` entries of its nested tables (TOML has no null)."""
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_drop_none(v) for v in value]
    return value


def best_scenario_toml(spec: RunSpec, best, fitness: float) -> str:
    """The tuned scenario as TOML for ``flockform run``: the run's config with the best gains and shape."""
    data = _drop_none({k: v for k, v in spec.config.items() if k != "optimize"})
    data["name"] = f"{spec.config['name']}-{spec.algorithm}-seed{spec.seed}"
    data["description"] = (
        f"Gains tuned by {spec.algorithm.upper()} (seed {spec.seed}) on scenario {spec.config['name']}: "
        f"cost {fitness:.6g} ({spec.scenario.optimize.fitness_rule}); flockform {__version__}"
    )
    data["gains"] = best.gains.model_dump()
    data["shape"] = best.shape.model_dump()
    header = "# Written by `flockform optimize`; run it with `flockform run <this file>`.\n"
    return header + tomli_w.dumps(drop_none(data))
