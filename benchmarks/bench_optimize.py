"""Benchmark of the optimisation (issue 6 targets): one run and the Table 1 estimate.

Measures, in one process on this machine:

1. the fitness of one generation (30 candidates × 500 steps, N = 31) with the
   plain NumPy engine (baseline) and with the fused compiled kernel (all
   threads, and one thread), and their ratio;
2. one optimisation run of ``--iterations`` generations (default 500, the
   paper's full run) with the fused kernel, checkpoints included; when fewer
   than 500 are run, the 500-iteration time is extrapolated and labelled so;
3. the Table 1 estimate: 12 such runs, serial.

Of the run, ``run_kernel_s`` is the time spent inside the compiled
all-pairs kernel (``flockform.engine.fused._run``, timed around each call)
and ``run_outside_kernel_s`` the rest: decoding, eq. 15, pymoo's
bookkeeping, the checkpoints. The script can time another tree's code:
``PYTHONPATH=OTHER/src python benchmarks/bench_optimize.py``.

The load average is printed too: on a shared machine other processes slow every number.
``targets`` are issue 6's (60 s per run, 15 min for Table 1), ``targets_issue_16`` issue 16's
(10 s per run, 3 min for the real ``flockform optimize --table1`` command, which this script does not run).

Usage::

    python benchmarks/bench_optimize.py                  # full 500-iteration run
    python benchmarks/bench_optimize.py --iterations 50  # timed fraction, extrapolated
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numba
import numpy as np

from flockform import __version__
from flockform.engine import fused as fused_engine
from flockform.optimize.problem import FormationProblem
from flockform.optimize.run import make_spec, run_optimization
from flockform.scenario.builtin import get_config

FULL_ITERATIONS = 500


def _time(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algorithm", default="gwo", choices=["ga", "pso", "gwo"])
    ap.add_argument("--scenario", type=int, default=1, choices=[1, 2, 3, 4])
    ap.add_argument("--iterations", type=int, default=FULL_ITERATIONS)
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the one-generation timings (best is kept)")
    args = ap.parse_args()

    scenario = f"optimize-{args.scenario}"
    cfg = get_config(scenario)
    X = np.random.default_rng(0).uniform(*FormationProblem(cfg, kernel="numpy").bounds(), size=(cfg.optimize.population, len(cfg.optimize.free)))

    t0 = time.perf_counter()
    fused = FormationProblem(cfg, kernel="fused")
    fused.fitness(X[:1])
    compile_s = time.perf_counter() - t0
    numpy_gen = _time(lambda: FormationProblem(cfg, kernel="numpy").fitness(X), max(1, args.repeat - 2))
    fused_gen = _time(lambda: fused.fitness(X), args.repeat)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    fused_gen_1 = _time(lambda: fused.fitness(X), args.repeat)
    numba.set_num_threads(threads)

    spec = make_spec(args.algorithm, scenario, seed=0, iterations=args.iterations, kernel="fused")
    kernel = fused_engine._run
    in_kernel = [0.0]

    def timed_kernel(*kernel_args):
        start = time.perf_counter()
        try:
            return kernel(*kernel_args)
        finally:
            in_kernel[0] += time.perf_counter() - start

    fused_engine._run = timed_kernel
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result = run_optimization(spec, tmp)
            run_s = time.perf_counter() - t0
    finally:
        fused_engine._run = kernel
    full_run = run_s * FULL_ITERATIONS / args.iterations
    label = "measured" if args.iterations == FULL_ITERATIONS else f"extrapolated from {args.iterations} iterations"
    report = {
        "version": __version__,
        "cpus": os.cpu_count(),
        "load_average_1min_at_end": round(os.getloadavg()[0], 2),
        "scenario": scenario,
        "algorithm": args.algorithm,
        "population": cfg.optimize.population,
        "steps": int(round(cfg.simulation.t_final / cfg.simulation.dt)),
        "n_agents": cfg.agents.n,
        "fused_compile_s": round(compile_s, 2),
        "generation_numpy_s": round(numpy_gen, 4),
        "generation_fused_s": round(fused_gen, 4),
        "speedup_fused_vs_numpy": round(numpy_gen / fused_gen, 1),
        "generation_fused_1_thread_s": round(fused_gen_1, 4),
        "kernel_threads": threads,
        "run_iterations": args.iterations,
        "run_s": round(run_s, 2),
        "run_kernel_s": round(in_kernel[0], 2),
        "run_outside_kernel_s": round(run_s - in_kernel[0], 2),
        "full_run_500_s": round(full_run, 1),
        "full_run_label": label,
        "table1_serial_estimate_s": round(12 * full_run, 0),
        "best_fitness": result["best_fitness"],
        "targets": {"full_run_s": 60, "table1_s": 900},
        "targets_issue_16": {"full_run_s": 10, "table1_s": 180},
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
