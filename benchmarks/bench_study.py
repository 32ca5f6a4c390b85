"""Time one case of ``flockform study formed`` (the fused kernel, the closest pair, the settled metric) per seed.

Runs :func:`flockform.formed_study.run_case` for one case (law, N,
integrator, leader speed, T) on a range of seeds in a child process, after a
warm-up in the same child (1 s of one seed and of two seeds, so that the
kernels of one member and of a batch are both loaded: the JIT compile or
cache load is not timed), and prints the child's wall time, user and system CPU time (the
system time is mostly page faults of fresh memory) and the wall time per seed.
With ``--baseline SRC`` the same case runs first with another checkout's
``src`` folder (one job), in the same command, and the ratio baseline / this
is printed; ``--jobs-baseline J`` instead times this code with ``J`` jobs
first (``run_case(..., jobs=J)``: chunks of seeds in local processes; with
more than one job the user and system times are the parent's only, since
joblib's worker processes outlive the call). The per-seed
outcomes of the two must be identical (checked), except with ``--baseline-set``.

Usage::

    python benchmarks/bench_study.py --n 1000 --seeds 0:10 --t-final 300
    python benchmarks/bench_study.py --n 1000 --seeds 0:10 --t-final 300 --baseline /path/to/other/src
    python benchmarks/bench_study.py --n 1000 --seeds 0:14 --t-final 300 --jobs-baseline 1 --jobs 2
    python benchmarks/bench_study.py --n 1000 --seeds 0:10 --t-final 300 --baseline-set model.hole_filling=0

``--baseline-set KEY=VALUE`` (repeatable) times this code with those settings
first (the outcomes then differ: only the time is compared).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, resource, sys, time
import numpy as np
from flockform.formed_study import case_config, run_case
mode, n, integrator, speed, t_final, a, b, jobs, sets = sys.argv[1:10]
kw = {"overrides": json.loads(sets)} if json.loads(sets) else {}
cfg = case_config(mode, int(n), integrator, float(speed), float(t_final), **kw)
warm = case_config(mode, int(n), integrator, float(speed), 1.0, **kw)
run_case(warm, [int(a)])
run_case(warm, [int(a), int(a) + 1])
r0 = resource.getrusage(resource.RUSAGE_SELF)
t0 = time.perf_counter()
tts, closest, nan = run_case(cfg, range(int(a), int(b)), **({"jobs": int(jobs)} if int(jobs) != 1 else {}))  # older trees have no jobs
wall = time.perf_counter() - t0
r1 = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"wall_s": wall, "user_s": r1.ru_utime - r0.ru_utime, "sys_s": r1.ru_stime - r0.ru_stime,
                  "outcome": [np.nan_to_num(tts, nan=-1.0).tolist(), closest.tolist(), nan.tolist()]}))
"""


def _overrides(pairs: list[str]) -> dict:
    """``KEY=VALUE`` strings as the dotted overrides of :func:`flockform.formed_study.case_config` (numbers as floats)."""
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        out[key] = float(value)
    return out


def _run(src: Path, args: argparse.Namespace, a: int, b: int, jobs: int, sets: dict) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src)}
    cmd = [sys.executable, "-c", CHILD, args.mode, str(args.n), args.integrator, str(args.leader_speed), str(args.t_final), str(a), str(b), str(jobs), json.dumps(sets)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", default="robust")
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--integrator", default="semi-implicit")
    parser.add_argument("--leader-speed", type=float, default=0.0)
    parser.add_argument("--t-final", type=float, default=300.0)
    parser.add_argument("--seeds", default="0:10", help="START:END")
    parser.add_argument("--baseline", type=Path, help="another checkout's src folder, timed first in the same command")
    parser.add_argument("--jobs", type=int, default=1, help="run_case's jobs; with --jobs-baseline, the baseline is this code with that many jobs")
    parser.add_argument("--jobs-baseline", type=int, help="time this code with this many jobs first, as the baseline")
    parser.add_argument(
        "--baseline-set", action="append", default=[], metavar="KEY=VALUE",
        help="time this code with these dotted overrides first, as the baseline (e.g. model.hole_filling=0); the outcomes may differ",
    )
    args = parser.parse_args()
    a, b = (int(x) for x in args.seeds.split(":"))
    print(f"case: law {args.mode}, N = {args.n}, {args.integrator}, leader {args.leader_speed} m/s, T = {args.t_final} s, seeds {a}:{b}; "
          f"load average at start: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print("| code | wall s | user s | sys s | wall s per seed |")
    print("|---|---|---|---|---|")
    runs = []
    plan = [("this", ROOT / "src", args.jobs, {})]
    if args.baseline:
        plan.insert(0, ("baseline", args.baseline, 1, {}))
    elif args.jobs_baseline is not None:
        plan.insert(0, (f"this, jobs = {args.jobs_baseline}", ROOT / "src", args.jobs_baseline, {}))
        plan[-1] = (f"this, jobs = {args.jobs}", ROOT / "src", args.jobs, {})
    elif args.baseline_set:
        sets = _overrides(args.baseline_set)
        plan.insert(0, (f"this, {' '.join(args.baseline_set)}", ROOT / "src", args.jobs, sets))
    for label, src, jobs, sets in plan:
        r = _run(src, args, a, b, jobs, sets)
        runs.append(r)
        print(f"| {label} | {r['wall_s']:.2f} | {r['user_s']:.2f} | {r['sys_s']:.2f} | {r['wall_s'] / (b - a):.3f} |", flush=True)
    if len(runs) == 2:
        same = runs[0]["outcome"] == runs[1]["outcome"]
        print(f"baseline / this: {runs[0]['wall_s'] / runs[1]['wall_s']:.2f}x wall; per-seed outcomes identical: {same}")
        if not same and not args.baseline_set:
            raise SystemExit("the per-seed outcomes differ")
    print(f"load average at end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
