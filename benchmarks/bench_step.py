"""Time per engine step for each α backend, the fused kernel, and a per-agent Python loop.

Run: ``.venv/bin/python benchmarks/bench_step.py`` (about 2 minutes on 2 cores).

Every figure is the best of k repeats after a warm-up call; JIT compile time
(the first call in this process) is reported separately. Ratios are against
the per-agent Python loop of ``loop_baseline.py``, measured in the same run;
before it is timed, the script checks that the loop's accelerations equal the
engine's.
"""

from __future__ import annotations

import os
import platform
import sys
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))

import loop_baseline  # noqa: E402

from flockform import __version__  # noqa: E402
from flockform.terms.control import StepContext  # noqa: E402
from flockform.engine.reference import simulate  # noqa: E402
from flockform.terms.backends import default_terms  # noqa: E402
from flockform.engine.fused import simulate_fused  # noqa: E402
from flockform.formation import Formation  # noqa: E402
from flockform.leader import Stationary  # noqa: E402
from flockform.params import BatchParams, ControllerParams  # noqa: E402
from flockform.scenario.runner import run_scenario  # noqa: E402
from flockform.state import State  # noqa: E402

DT = 0.1
SIZES = [(1, 31), (30, 31), (1, 100), (1, 1000)]
BACKENDS = ("dense", "kdtree", "numba")


def best_of(fn, k: int, budget_s: float = 1.5) -> np.ndarray:
    """Best (wall, CPU) time of up to ``k`` calls of ``fn`` after one warm-up call, in seconds.

    Stops early once ``budget_s`` seconds of wall time have been spent on timed
    calls (at least one is always made). Many short calls make the minimum
    robust to other processes sharing the cores; the process CPU time
    (``time.process_time``, all threads summed) is robust to them too.
    """
    fn()
    wall, cpu = [], []
    while len(wall) < k and sum(wall) < budget_s:
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return np.array([min(wall), min(cpu)])


def first_call(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def problem(B: int, N: int):
    """The paper's setting: gains of Sec. III-B, starts from N(0, 10²), stationary leader at 0."""
    params = BatchParams.from_params(ControllerParams(), batch=B)
    return State.random_normal(B, N, 2, std=10.0, seed=0), params, Stationary(np.zeros(2))


def engine_step(B, N, backend, n_steps, k):
    state, params, leader = problem(B, N)
    terms = default_terms(backend)
    return best_of(lambda: simulate(state, params, leader, t_final=n_steps * DT, record_every=n_steps, terms=terms), k) / n_steps


def fused_step(B, N, n_steps, k):
    state, params, leader = problem(B, N)
    return best_of(lambda: simulate_fused(state, params, leader, t_final=n_steps * DT, record_every=n_steps), k) / n_steps


def check_loop_baselines() -> tuple[float, float]:
    """Largest |u_loop − u_engine| of both loop styles over a random 2-member state with close agents."""
    rng = np.random.default_rng(1)
    B, N = 2, 20
    params = BatchParams.from_params([ControllerParams(), ControllerParams().with_vector([5.0, 1.0], ["c1_alpha", "c2_gamma"])])
    q, p = rng.normal(0.0, 2.0, (B, N, 2)), rng.normal(0.0, 1.0, (B, N, 2))
    q_r, p_r = np.array([0.5, -0.3]), np.array([0.2, 0.1])
    ones = np.ones((B, N), dtype=bool)
    ctx = StepContext(q, p, ones, ones, 0.0, np.tile(q_r, (B, 1)), np.tile(p_r, (B, 1)), params, Formation.uniform(B, 5.0, N))
    u_engine = sum(term(ctx) for term in default_terms("dense"))
    consts = loop_baseline.member_constants(params, N)
    u_scalar = np.array(loop_baseline.accelerations(q.tolist(), p.tolist(), consts, list(q_r), list(p_r)))
    u_vector = loop_baseline.accelerations_vector(q, p, consts, q_r, p_r)
    errs = (float(np.abs(u_scalar - u_engine).max()), float(np.abs(u_vector - u_engine).max()))
    if not max(errs) < 1e-10:
        raise SystemExit(f"a loop baseline disagrees with the engine: max |Δu| = {errs}")
    return errs


def print_table(times: dict, cols, cell) -> None:
    """A Markdown table with one row per (B, N) and ``cell(times[(B, N)], col)`` entries."""
    print("| B | N | " + " | ".join(cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for (B, N), t in times.items():
        print(f"| {B} | {N} | " + " | ".join(cell(t, c) for c in cols) + " |")
    print()


def main() -> None:
    print(f"flockform {__version__}, numpy {np.__version__}, numba {numba.__version__}, python {platform.python_version()}")
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}")
    print("load average at start (other processes share the cores): %.2f %.2f %.2f" % os.getloadavg())
    print()

    state, params, leader = problem(2, 8)
    jit_term = first_call(lambda: simulate(state, params, leader, t_final=DT, terms=default_terms("numba")))
    jit_fused = first_call(lambda: simulate_fused(state, params, leader, t_final=DT))
    print(f"JIT compile (first call, excluded below): numba term {jit_term:.2f} s, fused kernel {jit_fused:.2f} s")
    err_scalar, err_vector = check_loop_baselines()
    print(f"loop baselines check: max |u_loop - u_engine| = {err_scalar:.1e} (scalar), {err_vector:.1e} (vector)")
    print()

    # steps per timed call and repeats, chosen to keep the whole script under 3 minutes
    plan = {
        (1, 31): dict(steps=50, k=30, loop_steps=5, loop_k=10),
        (30, 31): dict(steps=20, k=30, loop_steps=1, loop_k=5),
        (1, 100): dict(steps=30, k=30, loop_steps=2, loop_k=5),
        (1, 1000): dict(steps=20, k=30, loop_steps=1, loop_k=1),
    }
    paths = (*BACKENDS, "fused")
    times = {}
    for B, N in SIZES:
        cfg = plan[(B, N)]
        st, prm, _ = problem(B, N)
        t = {
            "loop-vector": best_of(lambda: loop_baseline.run_vector(st.q, st.p, prm, [0.0, 0.0], [0.0, 0.0], cfg["loop_steps"], DT), cfg["loop_k"]),
            "loop-scalar": best_of(lambda: loop_baseline.run(st.q, st.p, prm, [0.0, 0.0], [0.0, 0.0], cfg["loop_steps"], DT), cfg["loop_k"]),
        }
        t = {name: secs / cfg["loop_steps"] for name, secs in t.items()}
        for be in BACKENDS:
            steps = 3 if (be == "dense" and N >= 1000) else cfg["steps"]
            t[be] = engine_step(B, N, be, steps, cfg["k"])
        t["fused"] = fused_step(B, N, 10 * cfg["steps"], cfg["k"])
        times[(B, N)] = t
    for w, clock in enumerate(("wall", "CPU (all threads summed)")):
        print(f"{clock} time per step (ms); dense/kdtree/numba are whole engine steps (simulate), fused is simulate_fused")
        print()
        print_table(times, ("loop-vector", "loop-scalar", *paths), lambda t, c: f"{t[c][w] * 1e3:.3g}")
        print(f"speed-up over the loops in {clock} time, this run: loop-vector / path (loop-scalar / path)")
        print()
        print_table(times, paths, lambda t, c: f"{t['loop-vector'][w] / t[c][w]:.0f}× ({t['loop-scalar'][w] / t[c][w]:.0f}×)")

    print("N = 8 paper scenario (run_scenario('polygon-failures'), 1200 steps, incl. metrics), best of up to 5:")
    for be in BACKENDS:
        wall, cpu = best_of(lambda: run_scenario("polygon-failures", overrides={"simulation.backend": be}), 5)
        print(f"  backend {be:7s} {wall:.3f} s wall, {cpu:.3f} s CPU")
    print()

    print("optimiser workload: B = 30, N = 31, 500 steps (T = 50 s) per iteration, x 500 iterations:")
    st, prm, ld = problem(30, 31)
    rows = {
        "fused": lambda: simulate_fused(st, prm, ld, t_final=50.0, integrator="semi-implicit", record_every=500),
        "numba": lambda: simulate(st, prm, ld, t_final=50.0, integrator="semi-implicit", record_every=500, terms=default_terms("numba")),
        "dense": lambda: simulate(st, prm, ld, t_final=50.0, integrator="semi-implicit", record_every=500),
    }
    rows["fused, 1 thread"] = lambda: simulate_fused(st, prm, ld, t_final=50.0, integrator="semi-implicit", record_every=500, parallel=False)
    for name, fn in rows.items():
        wall, cpu = best_of(fn, 2 if name == "dense" else 10)
        print(f"  {name:15s} {wall * 1e3:8.1f} ms/iteration wall -> {wall * 500:7.1f} s per 500 iterations ({cpu * 1e3:.1f} ms CPU)")
    print()
    print("load average at end: %.2f %.2f %.2f" % os.getloadavg())


if __name__ == "__main__":
    main()
