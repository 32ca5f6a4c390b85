"""Scale study: ms/step, ns/agent-step and peak RSS from N = 10³ to 10⁶, per backend and for ``flockform run``.

Run (about 15 minutes on 2 busy cores)::

    python benchmarks/bench_scale.py --plot docs/figures/scale.png
    NUMBA_NUM_THREADS=1 python benchmarks/bench_scale.py --paths fused numba --sizes 1000 10000 100000 1000000 --no-cli
    python benchmarks/bench_scale.py --only-cli

Every (path, N) is measured in a fresh child process, so its peak RSS
(``ru_maxrss``) is that path's alone (the interpreter, NumPy, SciPy and numba
included). Each child takes a warm-up call (JIT compile or cache load excluded)
and reports the best of k timed calls, as wall time and as process CPU time
(all threads summed). The load average is printed next to every row: other
processes share the two cores, and wall times inflate with them.

Paths
-----
``kdtree``  the engine with :class:`flockform.pairs.KDTreePairs` (the baseline: the
            fastest path before cell lists), ``simulate`` with the default γ term;
``numba``   the engine with the compiled cell-list α term and the compiled γ term
            (``default_terms("numba", batch=B, n_agents=N)``);
``fused``   :func:`flockform.engine.fused.simulate_fused` (cell list, agents over threads);
``dense``   the NumPy reference, only up to N = 3000 (its (N, N) matrices).

State: N agents uniform in a square at a density of 8 / (π r²) with fixed
spacing d = 1 (r = κ d = 1.2), so every agent has about 8 neighbours in range
at every N; zero velocities; the paper's gains (Sec. III-B); stationary leader
at the centre, d_L = side / 3. The in-range pair count P of the start is
printed, and ``fused`` ns per in-range pair = step time / P.

Also measured: the whole pipeline ``flockform run`` at N = 10⁵ (100 steps,
metrics, trajectory saved every 10th step), ``flockform --help``, and the first
and second ``flockform optimize`` call with an empty JIT cache folder.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = (1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000)
PATHS = ("kdtree", "numba", "fused", "dense")
#: The CLI, run so that it reports its own peak RSS and CPU time on stderr
#: (``MAXRSS_KB n``, ``CPU_S x``: user + system, the interpreter's start included).
CLI = [
    sys.executable,
    "-c",
    "import resource, sys\n"
    "rc = 1\n"
    "try:\n"
    "    from flockform.cli import main\n"
    "    rc = main(sys.argv[1:])\n"
    "except SystemExit as exit:\n"
    "    rc = exit.code or 0\n"
    "finally:\n"
    "    use = resource.getrusage(resource.RUSAGE_SELF)\n"
    "    print('MAXRSS_KB', use.ru_maxrss, file=sys.stderr)\n"
    "    print('CPU_S', use.ru_utime + use.ru_stime, file=sys.stderr)\n"
    "sys.exit(rc)\n",
]


def load() -> str:
    return "%.1f %.1f %.1f" % os.getloadavg()


def _problem(n: int):
    import numpy as np

    from flockform.formation import Formation
    from flockform.leader import Stationary
    from flockform.params import BatchParams, ControllerParams
    from flockform.state import State

    rho = 8.0 / (np.pi * 1.2**2)
    side = float(np.sqrt(n / rho))
    q = np.random.default_rng(0).uniform(-side / 2, side / 2, (1, n, 2))
    state = State(q=q, p=np.zeros_like(q), alive=np.ones((1, n), dtype=bool))
    params = BatchParams.from_params(ControllerParams(), batch=1)
    formation = Formation(d_L=np.array([side / 3]), n_agents=np.array([n]), fixed_spacing=np.array([1.0]))
    return state, params, formation, Stationary(np.zeros(2))


def child(path: str, n: int, steps: int, k: int) -> dict:
    """Time ``steps`` steps of ``path`` at N = n, best of k after a warm-up; peak RSS of this process."""
    import numba
    import numpy as np

    from flockform.engine.fused import simulate_fused
    from flockform.engine.reference import simulate
    from flockform.terms.backends import default_terms
    from flockform.terms.cells import neighbour_pairs

    state, params, formation, leader = _problem(n)
    kw = dict(t_final=steps * 0.1, formation=formation, record_every=steps)
    if path == "fused":
        run = lambda: simulate_fused(state, params, leader, **kw)  # noqa: E731
    else:
        terms = default_terms(path, batch=1, n_agents=n)
        run = lambda: simulate(state, params, leader, terms=terms, **kw)  # noqa: E731
    t0 = time.perf_counter()
    run()
    warm = time.perf_counter() - t0
    wall, cpu = [], []
    for _ in range(k):
        t0, c0 = time.perf_counter(), time.process_time()
        run()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    ok, pairs = neighbour_pairs(state.q[0], state.alive[0], 1.2, 2 * n)
    return {
        "path": path,
        "n": n,
        "steps": steps,
        "k": k,
        "ms_step": 1e3 * min(wall) / steps,
        "cpu_ms_step": 1e3 * min(cpu) / steps,
        "warmup_s": warm,
        "pairs": int(pairs.shape[0]),
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "threads": numba.get_num_threads(),
        "load": load(),
    }


def steps_for(n: int) -> tuple[int, int]:
    """(steps per call, timed calls) for N = n: about a second of work per call."""
    if n <= 1_000:
        return 200, 5
    if n <= 10_000:
        return 40, 5
    if n <= 100_000:
        return 10, 3
    return 3, 2


def measure_paths(sizes, paths) -> list[dict]:
    rows = []
    for n in sizes:
        for path in paths:
            if path == "dense" and n > 3_000:
                continue
            steps, k = steps_for(n)
            if path == "dense":  # a reference point only: its step costs O(N²)
                steps, k = 5, 2
            elif path == "kdtree" and n >= 300_000:
                steps, k = 2, 2
            out = subprocess.run([sys.executable, __file__, "--child", path, str(n), str(steps), str(k)], capture_output=True, text=True, env=_env())
            if out.returncode != 0:
                print(f"{path} N={n}: failed\n{out.stderr[-2000:]}", flush=True)
                continue
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(
                f"{path:>6} N={n:>8}  {row['ms_step']:10.3f} ms/step wall  {row['cpu_ms_step']:10.3f} ms/step CPU  "
                f"{1e6 * row['ms_step'] / n:8.1f} ns/agent-step  RSS {row['rss_mb']:7.0f} MB  pairs {row['pairs']}  load {row['load']}",
                flush=True,
            )
    return rows


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def timed(cmd: list[str], env: dict, cwd: str, cpu: list | None = None) -> tuple[float, float, int]:
    """(wall s, peak RSS MB the command reported, return code) of one CLI command; its CPU s is appended to ``cpu``."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        print(out.stderr[-2000:], flush=True)
    rss = [line.split()[1] for line in out.stderr.splitlines() if line.startswith("MAXRSS_KB ")]
    if cpu is not None:
        cpu += [float(line.split()[1]) for line in out.stderr.splitlines() if line.startswith("CPU_S ")][-1:]
    return wall, (int(rss[-1]) / 1024 if rss else float("nan")), out.returncode


def measure_cli(args_help_only: bool = False) -> None:
    tmp = tempfile.mkdtemp(prefix="flockform-bench-")
    env = _env()
    cpu: list[float] = []
    best_help = min(timed(CLI + ["--help"], env, tmp, cpu)[0] for _ in range(5))
    print(f"flockform --help: best of 5 {best_help:.3f} s wall, {min(cpu):.3f} s CPU  (load {load()})", flush=True)
    if args_help_only:
        return
    pipeline = CLI + [
        "run", "polygon-failures", "--out", "scale-run", "--no-figures",
        "--set", "agents.n=100000", "--set", "shape.d_L=2000", "--set", "failures.count=0",
        "--set", "simulation.t_final=10", "--set", "simulation.record_every=10",
    ]  # fmt: skip
    wall, rss, rc = timed(pipeline, env, tmp)
    print(f"flockform run N=1e5, 100 steps, metrics + trajectory every 10th step, --no-figures: {wall:.1f} s, peak RSS {rss:.0f} MB, rc {rc}  (load {load()})", flush=True)
    size = sum(p.stat().st_size for p in Path(tmp, "scale-run").rglob("*") if p.is_file())
    print(f"  run directory {size / 2**20:.1f} MiB", flush=True)
    wall, rss, rc = timed([x for x in pipeline if x != "--no-figures"] + ["--out", "scale-run-fig"], env, tmp)
    print(f"same with figures (2000 of 100000 agents drawn): {wall:.1f} s, peak RSS {rss:.0f} MB, rc {rc}  (load {load()})", flush=True)
    cache = tempfile.mkdtemp(prefix="flockform-jit-")
    opt = CLI + ["optimize", "--scenario", "1", "--algorithm", "pso", "--iterations", "1", "--no-progress"]
    env_cache = _env(NUMBA_CACHE_DIR=cache)
    first = timed(opt + ["--out", "opt1"], env_cache, tmp)
    second = timed(opt + ["--out", "opt2"], env_cache, tmp)
    print(f"flockform optimize --iterations 1 (fused kernel), empty JIT cache: first call {first[0]:.1f} s, second call {second[0]:.1f} s  (load {load()})", flush=True)


def fit_exponent(rows: list[dict], path: str) -> float | None:
    import numpy as np

    pts = sorted((r["n"], r["ms_step"]) for r in rows if r["path"] == path)
    if len(pts) < 2:
        return None
    n, t = np.log(np.array(pts)).T
    return float(np.polyfit(n, t, 1)[0])


def table(rows: list[dict]) -> str:
    sizes = sorted({r["n"] for r in rows})
    paths = [p for p in PATHS if any(r["path"] == p for r in rows)]
    get = {(r["path"], r["n"]): r for r in rows}
    lines = ["| N | " + " | ".join(f"{p} ms/step" for p in paths) + " | fused ns/agent-step | fused ns/pair | fused RSS MB | kdtree / fused | load |", "|---" * (len(paths) + 6) + "|"]
    for n in sizes:
        cells = [f"{get[(p, n)]['ms_step']:.3g}" if (p, n) in get else "–" for p in paths]
        f = get.get(("fused", n))
        kd = get.get(("kdtree", n))
        extra = [
            f"{1e6 * f['ms_step'] / n:.0f}" if f else "–",
            f"{1e6 * f['ms_step'] / max(f['pairs'], 1):.1f}" if f else "–",
            f"{f['rss_mb']:.0f}" if f else "–",
            f"{kd['ms_step'] / f['ms_step']:.1f}×" if f and kd else "–",
            f["load"] if f else "–",
        ]
        lines.append(f"| {n:,} | " + " | ".join(cells + extra) + " |")
    return "\n".join(lines)


def plot(rows: list[dict], path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.add_subplot()
    for p in PATHS:
        pts = sorted((r["n"], r["ms_step"]) for r in rows if r["path"] == p)
        if pts:
            ax.loglog(*zip(*pts), marker="o", label=p)
    for n, target in ((1e4, 2.0), (1e5, 20.0), (1e6, 250.0)):
        ax.plot([n], [target], marker="_", markersize=18, color="k")
    ax.plot([], [], marker="_", color="k", linestyle="none", label="issue targets")
    ax.set_xlabel("agents N")
    ax.set_ylabel("wall time per step (ms)")
    ax.set_title("One step of eq. 3–4 on 2 shared cores (B = 1)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120, bbox_inches="tight")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=4, metavar=("PATH", "N", "STEPS", "K"), help=argparse.SUPPRESS)
    parser.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    parser.add_argument("--paths", nargs="*", default=list(PATHS))
    parser.add_argument("--plot", help="write the log-log plot here (PNG)")
    parser.add_argument("--json", help="write the measured rows here")
    parser.add_argument("--no-cli", action="store_true", help="skip the CLI measurements")
    parser.add_argument("--only-cli", action="store_true", help="only the CLI measurements")
    parser.add_argument("--only-help", action="store_true", help="only `flockform --help`")
    args = parser.parse_args()
    if args.child:
        path, n, steps, k = args.child
        print(json.dumps(child(path, int(n), int(steps), int(k))))
        return
    import numba
    import numpy

    print(f"python {platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}")
    print(f"load average at start: {load()}", flush=True)
    if args.only_cli or args.only_help:
        measure_cli(args.only_help)
        print(f"load average at end: {load()}")
        return
    rows = measure_paths(args.sizes, args.paths)
    print()
    print(table(rows))
    for p in ("fused", "numba", "kdtree"):
        e = fit_exponent(rows, p)
        if e is not None:
            print(f"growth exponent {p} (log-log fit of ms/step over N = {min(args.sizes):,} … {max(args.sizes):,}): {e:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, args.plot)
    if not args.no_cli:
        print()
        measure_cli()
    print(f"load average at end: {load()}")


if __name__ == "__main__":
    main()
