"""How often does the polygon re-form after every failure? (docs/model.md)

Runs the built-in ``polygon-failures`` scenario for many seeds in one batched
call and counts, per phase (N = 8, 7, …, 3), the seeds whose formation meets
the ``formed`` predicate (every agent within 2 % of d_L, every angular gap
within 5 % of eq. 8's d) before the next failure.

Usage: python scripts/polygon_failure_study.py [--seeds 100] [--integrator semi-implicit]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flockform as ff


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100, help="number of seeds 0..S-1")
    ap.add_argument("--integrator", default="semi-implicit", choices=["euler", "semi-implicit"])
    ap.add_argument("--mode", default="removed", choices=["removed", "frozen"])
    args = ap.parse_args()
    start = time.perf_counter()
    res = ff.run_scenario(
        "polygon-failures",
        seeds=range(args.seeds),
        overrides={"simulation.integrator": args.integrator, "failures.mode": args.mode},
    )
    elapsed = time.perf_counter() - start
    reports = [ff.reformation_report(res.trajectory, b) for b in range(args.seeds)]
    print(f"flockform {ff.__version__}: polygon-failures, {args.seeds} seeds, integrator={args.integrator}, mode={args.mode}")
    print(f"batched run time: {elapsed:.1f} s")
    print("| N | d (eq. 8) | formed before next change | median time to form (s) |")
    print("|---|---|---|---|")
    for k in range(6):
        phases = [r[k] for r in reports if len(r) > k]
        ok = [ph for ph in phases if ph["formed"]]
        med = np.median([ph["time_to_form_s"] for ph in ok]) if ok else float("nan")
        print(f"| {phases[0]['n_agents']} | {phases[0]['spacing']:.4f} | {len(ok)}/{len(phases)} | {med:.1f} |")
    all_ok = [b for b, r in enumerate(reports) if len(r) == 6 and all(ph["formed"] for ph in r)]
    print(f"every phase formed: {len(all_ok)}/{args.seeds} seeds; final frame formed: {sum(m['formed'] for m in res.metrics)}/{args.seeds}")
    print(f"first seeds with every phase formed: {all_ok[:10]}")


if __name__ == "__main__":
    main()
