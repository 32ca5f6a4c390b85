"""The fused cell-list step: where its time goes, ns per in-range pair, and this tree against a baseline tree.

Run (a few minutes on 2 busy cores)::

    python benchmarks/bench_cells.py --breakdown
    python benchmarks/bench_cells.py --baseline /work/main/src
    python benchmarks/bench_cells.py --pair-cost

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

``--pair-cost`` measures the cost per in-range pair of the all-pairs kernel
of small N (the optimisers' loop) on states where *every* pair is in range
(N agents uniform in a disc of radius 0.49 r, so every distance is below
0.98 r; the paper's gains, d from eq. 8 with d_L = 5), next to the cell-list
kernel on the scale-study state. One thread, CPU time (``time.thread_time``,
best of k): the α sums alone (:func:`flockform.terms.kernels.alpha_member`,
the plain loop that evaluates the law pair by pair, and
:func:`flockform.terms.kernels.alpha_member_listed`, the pair list with block
evaluation that the fused loop uses, its list kept), repeated on a fixed state;
and whole fused steps (``simulate_fused`` of a batch of B members for a few
steps, divided by the in-range pairs counted on the recorded frames of every
step). For the cell list: the α rows (:func:`flockform.terms.kernels.alpha_cells`)
on the scale-study start state, and its whole fused step (mean pairs over the
run's steps, as above).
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



def best_thread_time(f, repeats: int, warm_up: bool = False) -> float:
    """Smallest CPU time of this thread (``time.thread_time``, s) over ``repeats`` calls of ``f``, after one untimed call if ``warm_up``."""
    if warm_up:
        f()
    times = []
    for _ in range(repeats):
        t0 = time.thread_time()
        f()
        times.append(time.thread_time() - t0)
    return min(times)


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
        return best_thread_time(f, repeats)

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


def _packed_problem(n: int, batch: int, seed: int = 0):
    """B members of n agents uniform in a disc of radius 0.49 r around the leader's origin: every pair within r."""
    import numpy as np

    from flockform.formation import Formation
    from flockform.geometry import interaction_range
    from flockform.leader import Stationary
    from flockform.params import BatchParams, ControllerParams
    from flockform.state import State

    params = BatchParams.from_params(ControllerParams(), batch=batch)
    formation = Formation(d_L=params.d_L, n_agents=np.full(batch, n))
    r = float(interaction_range(formation.spacing, params.kappa)[0])
    rng = np.random.default_rng(seed)
    radius = 0.49 * r * np.sqrt(rng.uniform(size=(batch, n)))
    angle = rng.uniform(0, 2 * np.pi, size=(batch, n))
    q = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
    return State.at_rest(q), params, formation, Stationary(np.zeros(2)), r


def pair_cost(sizes, cell_n: int, repeats: int) -> None:
    import numba
    import numpy as np
    from numba import njit

    from bench_scale import _problem
    from flockform.engine.fused import simulate_fused
    from flockform.terms.cells import default_max_cells, neighbour_pairs
    from flockform.terms.kernels import alpha_cells, alpha_member, alpha_member_listed, member_coefficients, verlet_work

    numba.set_num_threads(1)

    @njit(error_model="numpy")
    def plain(q, p, c, reps):
        out = np.zeros_like(q)
        sensed = np.ones(q.shape[0], dtype=np.bool_)
        for _ in range(reps):
            alpha_member(q, p, sensed, c, out)
        return out

    @njit(error_model="numpy")
    def listed(q, p, c, reps):
        out = np.zeros_like(q)
        work = verlet_work(q.shape[0], q.shape[1])
        for _ in range(reps):
            alpha_member_listed(q, p, c, out, 0.5, work)
        return out

    def best(f) -> float:
        return best_thread_time(f, repeats, warm_up=True)

    def pairs_in(q, r) -> int:
        diff = q[:, None] - q[None]
        return int((np.sum(np.einsum("ijd,ijd->ij", diff, diff) < r * r) - q.shape[0]) // 2)  # each unordered pair once

    print(f"ns per in-range pair, one thread, CPU time (best of {repeats}); target of issue 16: 5 ns")
    print("| kernel | state | in-range pairs | ns per in-range pair |")
    print("|---|---|---|---|")
    for n in sizes:
        state, params, formation, leader, r = _packed_problem(n, 1)
        c = member_coefficients(params, formation.spacing, formation.d_L)[0]
        q, p = state.q[0], np.random.default_rng(1).normal(size=state.q[0].shape)
        pairs = pairs_in(q, r)
        assert pairs == n * (n - 1) // 2, "every pair must be in range"
        reps = max(1, 2_000_000 // pairs)
        np.testing.assert_array_equal(plain(q, p, c, 1), listed(q, p, c, 1))
        for name, f in (("α sums, plain all-pairs loop (alpha_member)", plain), ("α sums, pair list + block law (alpha_member_listed)", listed)):
            t = best(lambda: f(q, p, c, reps))
            print(f"| {name} | N = {n}, all pairs in range | {pairs:,} | {1e9 * t / (reps * pairs):.2f} |", flush=True)
        batch, steps = max(1, 200_000 // pairs), 3
        state, params, formation, leader, r = _packed_problem(n, batch)
        kw = dict(t_final=steps * 0.1, formation=formation, pair_search="all")
        tr = simulate_fused(state, params, leader, record_every=1, **kw)
        counted = sum(pairs_in(tr.q[k, b], r) for k in range(steps) for b in range(batch))
        t = best(lambda: simulate_fused(state, params, leader, record_every=steps, **kw))
        print(f"| whole fused step (simulate_fused, all pairs), B = {batch} | N = {n}, packed start, {steps} steps | {counted / (steps * batch):,.0f} per member-step | {1e9 * t / counted:.2f} |", flush=True)
    state, params, formation, leader = _problem(cell_n)
    c = member_coefficients(params, formation.spacing, formation.d_L)[0]
    q, p = state.q[0], np.zeros_like(state.q[0])
    alive = np.ones(cell_n, dtype=bool)
    start_pairs = neighbour_pairs(q, alive, 1.2, 2 * cell_n)[1].shape[0]
    out = np.zeros_like(q)
    mc = default_max_cells(cell_n)
    t = best(lambda: alpha_cells(q, p, alive, c, out, mc))
    print(f"| α rows, cell list (alpha_cells) | scale-study start, N = {cell_n:,} | {start_pairs:,} | {1e9 * t / start_pairs:.2f} |")
    steps, _ = steps_for(cell_n)
    kw = dict(t_final=steps * 0.1, formation=formation, pair_search="cells")
    t = best(lambda: simulate_fused(state, params, leader, record_every=steps, **kw))
    mean = mean_pairs(cell_n, steps)
    print(f"| whole fused step (simulate_fused, cell list) | scale-study run, N = {cell_n:,}, {steps} steps | {mean:,.0f} per step (mean) | {1e9 * t / (steps * mean):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=3, type=int, metavar=("N", "STEPS", "K"), help=argparse.SUPPRESS)
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2], help="numba thread counts to time (default 1 2)")
    parser.add_argument("--baseline", help="src folder of another checkout, timed in the same run")
    parser.add_argument("--breakdown", action="store_true", help="time each part of a step (one thread)")
    parser.add_argument("--repeats", type=int, default=3, help="replays per part in --breakdown, timed calls in --pair-cost")
    parser.add_argument("--pair-cost", action="store_true", help="ns per in-range pair with every pair in range (all-pairs kernel of small N) beside the cell list")
    parser.add_argument("--pair-sizes", type=int, nargs="*", default=[31, 100], help="N of the packed states of --pair-cost")
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    import numba
    import numpy

    print(f"numpy {numpy.__version__}, numba {numba.__version__}, {os.cpu_count()} cores; load average at start: {load()}", flush=True)
    if args.pair_cost:
        pair_cost(args.pair_sizes, args.sizes[0], max(args.repeats, 5))
    elif args.breakdown:
        breakdown(args.sizes, args.repeats)
    else:
        compare(args.sizes, args.threads, args.baseline)
    print(f"load average at end: {load()}")


if __name__ == "__main__":
    main()
