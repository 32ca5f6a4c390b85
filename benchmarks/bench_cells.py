"""The fused cell-list step: where its time goes, ns per in-range pair, and this tree against a baseline tree.

Run (a few minutes on 2 busy cores)::

    python benchmarks/bench_cells.py --breakdown
    python benchmarks/bench_cells.py --baseline /work/main/src

State and dynamics are those of ``benchmarks/bench_scale.py`` (N agents uniform
in a square, about 8 neighbours in range at the start, d = 1, the paper's gains,
explicit Euler at dt = 0.1, stationary leader at the centre, d_L = side / 3),
run for the same number of steps as there (40 at N = 10⁴, 10 at 10⁵, 3 at 10⁶).

``--breakdown`` replays the frames of such a run (recorded every step, one
thread) through each part of a step: the cell-list build
(:func:`flockform.terms.cells.build_cells`), the gather into cell order, the α
rows (:func:`flockform.terms.kernels._cell_rows`), and the γ term with the
candidate update and divergence flags; it prints the mean CPU time of each per
step (``time.thread_time``, best of k replays), the whole fused step for
comparison, the in-range pairs per step and the largest displacement of an
agent per step (what a Verlet list with skin s would have to stay below, s / 2).

The default mode times ``simulate_fused`` (the default ``pair_search``) in a
fresh child process per (tree, N, threads), for this tree and, with
``--baseline SRC``, for another checkout's ``src`` folder in the same run
(ratios baseline / this). Each child takes a warm-up call (JIT compile or cache
load excluded) and reports the best of k calls as wall time and as process CPU
time (all threads summed). ns per pair is the step time divided by the mean
in-range pair count over the run's steps (counted from the recorded frames,
each unordered pair once).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def load() -> str:
    return "%.1f %.1f %.1f" % os.getloadavg()


def steps_for(n: int) -> tuple[int, int]:
    """(steps per call, timed calls): the step counts of bench_scale.py."""
    from bench_scale import steps_for as scale_steps

    steps, k = scale_steps(n)
    return steps, max(k, 5 if n <= 100_000 else 3)


def mean_pairs(n: int, steps: int) -> float:
    """Mean in-range pairs over the steps of the benchmark run at N = n (this tree's kernel)."""
    import numpy as np

    from bench_scale import _problem
    from flockform.engine.fused import simulate_fused
    from flockform.terms.cells import neighbour_pairs

    state, params, formation, leader = _problem(n)
    tr = simulate_fused(state, params, leader, t_final=steps * 0.1, formation=formation, record_every=1)
    alive = np.ones(n, dtype=bool)
    return float(np.mean([neighbour_pairs(tr.q[k, 0], alive, 1.2, 2 * n)[1].shape[0] for k in range(steps)]))


def child(n: int, steps: int, k: int) -> dict:
    import numba

    from bench_scale import _problem
    from flockform.engine.fused import simulate_fused

    state, params, formation, leader = _problem(n)
    kw = dict(t_final=steps * 0.1, formation=formation, record_every=steps)
    simulate_fused(state, params, leader, **kw)
    wall, cpu = [], []
    for _ in range(k):
        t0, c0 = time.perf_counter(), time.process_time()
        simulate_fused(state, params, leader, **kw)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {"n": n, "steps": steps, "ms_step": 1e3 * min(wall) / steps, "cpu_ms_step": 1e3 * min(cpu) / steps, "threads": numba.get_num_threads(), "load": load()}


def compare(sizes, threads, baseline: str | None) -> None:
    trees = [("this", str(ROOT / "src"))] + ([("baseline", baseline)] if baseline else [])
    pairs = {n: mean_pairs(n, steps_for(n)[0]) for n in sizes}
    rows = {}
    for n in sizes:
        steps, k = steps_for(n)
        for t in threads:
            for name, src in trees:
                env = dict(os.environ, PYTHONPATH=src, NUMBA_NUM_THREADS=str(t))
                out = subprocess.run([sys.executable, __file__, "--child", str(n), str(steps), str(k)], capture_output=True, text=True, env=env)
                if out.returncode != 0:
                    print(f"{name} N={n} threads={t}: failed\n{out.stderr[-2000:]}", flush=True)
                    continue
                r = json.loads(out.stdout.strip().splitlines()[-1])
                rows[(name, n, t)] = r
                print(
                    f"{name:>8} N={n:>8} threads {t}: {r['ms_step']:9.3f} ms/step wall {r['cpu_ms_step']:9.3f} ms/step CPU  "
                    f"{1e6 * r['ms_step'] / pairs[n]:7.1f} ns/pair wall {1e6 * r['cpu_ms_step'] / pairs[n]:7.1f} ns/pair CPU  load {r['load']}",
                    flush=True,
                )
    print()
    head = "| N | threads | mean pairs | this ms/step wall | this ms/step CPU | this ns/pair CPU |"
    if baseline:
        head += " baseline ms/step wall | baseline ms/step CPU | baseline ns/pair CPU | CPU ratio baseline / this | load |"
    else:
        head += " load |"
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    for n in sizes:
        for t in threads:
            a = rows.get(("this", n, t))
            if a is None:
                continue
            cells = [f"{n:,}", str(t), f"{pairs[n]:,.0f}", f"{a['ms_step']:.3g}", f"{a['cpu_ms_step']:.3g}", f"{1e6 * a['cpu_ms_step'] / pairs[n]:.1f}"]
            if baseline:
                b = rows.get(("baseline", n, t))
                cells += [f"{b['ms_step']:.3g}", f"{b['cpu_ms_step']:.3g}", f"{1e6 * b['cpu_ms_step'] / pairs[n]:.1f}", f"{b['cpu_ms_step'] / a['cpu_ms_step']:.1f}×"] if b else ["–"] * 4
            cells.append(a["load"])
            print("| " + " | ".join(cells) + " |")


def breakdown(sizes, repeats: int) -> None:
    import numba
    import numpy as np
    from numba import njit

    from bench_scale import _problem
    from flockform.engine.checks import DIVERGENCE_BOUND
    from flockform.engine.fused import simulate_fused
    from flockform.terms.cells import build_cells, default_max_cells, neighbour_pairs
    from flockform.terms.kernels import I_R_CUT, _cell_rows, gamma_rows, member_coefficients

    numba.set_num_threads(1)

    @njit(error_model="numpy")
    def gather(q, p, order, perm, qs, ps, perm_s):
        for a in range(order.shape[0]):
            j = order[a]
            perm_s[a] = perm[j]
            for d in range(q.shape[1]):
                qs[a, d] = q[j, d]
                ps[a, d] = p[j, d]

    @njit(error_model="numpy")
    def gamma_update(qs, ps, us, lq, lp, c, dt, bound, q, p):
        bad = -1
        gamma_rows(qs, ps, lq, lp, c, us, 0, qs.shape[0])
        for a in range(qs.shape[0]):
            for d in range(qs.shape[1]):
                qn = qs[a, d] + dt * ps[a, d]
                pn = ps[a, d] + dt * us[a, d]
                q[a, d] = qn
                p[a, d] = pn
                if not (abs(qn) <= bound and abs(pn) <= bound) and bad < 0:
                    bad = a
        return bad

    def best(f) -> float:
        c = []
        for _ in range(repeats):
            c0 = time.thread_time()
            f()
            c.append(time.thread_time() - c0)
        return min(c)

    print(f"breakdown, one thread, CPU time per step (thread_time, best of {repeats} replays of the recorded frames)")
    for n in sizes:
        steps, _ = steps_for(n)
        state, params, formation, leader = _problem(n)
        kw = dict(t_final=steps * 0.1, formation=formation)
        tr = simulate_fused(state, params, leader, record_every=1, **kw)
        c = member_coefficients(params, formation.spacing, formation.d_L)[0]
        mc = default_max_cells(n)
        alive = np.ones(n, dtype=bool)
        lq, lp = np.zeros(2), np.zeros(2)
        parts = {"build": 0.0, "gather": 0.0, "alpha": 0.0, "gamma+update": 0.0}
        disp, pairs, hashed_steps = [], [], 0
        perm = np.arange(n)
        for k in range(steps):
            q, p = tr.q[k, 0].copy(), tr.p[k, 0].copy()
            build_cells(q, alive, c[I_R_CUT], mc)
            parts["build"] += best(lambda: build_cells(q, alive, c[I_R_CUT], mc))
            ok, order, _, starts, dims, coords, hashed = build_cells(q, alive, c[I_R_CUT], mc)
            hashed_steps += bool(hashed)
            qs, ps, us, spill, perm_s = np.empty_like(q), np.empty_like(q), np.empty_like(q), np.zeros_like(q), np.empty_like(perm)
            gather(q, p, order, perm, qs, ps, perm_s)
            parts["gather"] += best(lambda: gather(q, p, order, perm, qs, ps, perm_s))

            def alpha():
                spill[:] = 0.0
                _cell_rows(qs, ps, coords, starts, dims, hashed, c, 0, n, us, spill)
                us[:] += spill

            alpha()
            parts["alpha"] += best(alpha)
            qn, pn, u_alpha = np.empty_like(q), np.empty_like(q), us.copy()
            gamma_update(qs, ps, us, lq, lp, c, 0.1, DIVERGENCE_BOUND, qn, pn)
            parts["gamma+update"] += best(lambda: gamma_update(qs, ps, us, lq, lp, c, 0.1, DIVERGENCE_BOUND, qn, pn))
            us[:] = u_alpha
            disp.append(float(np.linalg.norm(tr.q[k + 1, 0] - tr.q[k, 0], axis=1).max()))
            pairs.append(neighbour_pairs(q, alive, 1.2, 2 * n)[1].shape[0])
        simulate_fused(state, params, leader, record_every=steps, **kw)
        whole = best(lambda: simulate_fused(state, params, leader, record_every=steps, **kw)) / steps
        total = sum(parts.values()) / steps
        print(f"\nN = {n:,}, {steps} steps, mean in-range pairs per step {np.mean(pairs):,.0f}, steps on hashed buckets {hashed_steps} of {steps}, load {load()}")
        print("| part | CPU ms/step | share of the parts |")
        print("|---|---|---|")
        for name, t in parts.items():
            print(f"| {name} | {1e3 * t / steps:.3f} | {100 * t / steps / total:.0f} % |")
        print(f"| sum of the parts | {1e3 * total:.3f} | 100 % |")
        print(f"| whole fused step (simulate_fused, one thread) | {1e3 * whole:.3f} | {100 * whole / total:.0f} % |")
        print(f"α rows per in-range pair: {1e9 * parts['alpha'] / steps / np.mean(pairs):.1f} ns; whole step per pair: {1e9 * whole / np.mean(pairs):.1f} ns")
        d = np.array(disp)
        print(f"largest agent displacement per step / r: median {np.median(d) / 1.2:.2f}, min {d.min() / 1.2:.2f}, max {d.max() / 1.2:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=3, type=int, metavar=("N", "STEPS", "K"), help=argparse.SUPPRESS)
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2], help="numba thread counts to time (default 1 2)")
    parser.add_argument("--baseline", help="src folder of another checkout, timed in the same run")
    parser.add_argument("--breakdown", action="store_true", help="time each part of a step (one thread)")
    parser.add_argument("--repeats", type=int, default=3, help="replays per part in --breakdown")
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    import numba
    import numpy

    print(f"numpy {numpy.__version__}, numba {numba.__version__}, {os.cpu_count()} cores; load average at start: {load()}", flush=True)
    if args.breakdown:
        breakdown(args.sizes, args.repeats)
    else:
        compare(args.sizes, args.threads, args.baseline)
    print(f"load average at end: {load()}")


if __name__ == "__main__":
    main()
