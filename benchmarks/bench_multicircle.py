"""Cost of the multi-circle scenarios: one full 200 s run, and a batch of seeds.

Usage::

    .venv/bin/python benchmarks/bench_multicircle.py [--batch 20] [--t-final 200]

For each Table 3 scenario it reports, all measured in this run:

* the wall time of one run (B = 1, 2000 steps);
* the ratio to the baseline: the same scenario without its ``[rings]`` table
  (single-circle γ term, same N, same steps), i.e. the cost of the eq. 10 action
  and the ring metrics;
* the wall time of one batched run of ``--batch`` seeds, and its ratio to
  ``batch ×`` the single-run time (below 1 means batching pays).
"""

from __future__ import annotations

import argparse
import time

from flockform import __version__, run_scenario
from flockform.scenario.builtin import get_config

SCENARIOS = ("multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon")


def _wall(cfg, seeds) -> float:
    t0 = time.perf_counter()
    run_scenario(cfg, seeds=seeds)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--t-final", type=float, default=200.0)
    args = ap.parse_args()
    print(f"flockform {__version__}; t_final = {args.t_final} s, dt = 0.1 s, batch = {args.batch}")
    print(f"{'scenario':<24}{'N':>4}{'run [s]':>10}{'baseline [s]':>14}{'ratio':>8}{'batch [s]':>11}{'batch/(B×run)':>15}")
    for name in SCENARIOS:
        cfg = get_config(name, {"simulation.t_final": args.t_final})
        baseline = cfg.model_copy(update={"rings": None})
        t_base = _wall(baseline, [0])
        t_ring = _wall(cfg, [0])
        t_batch = _wall(cfg, list(range(args.batch)))
        print(f"{name:<24}{cfg.agents.n:>4}{t_ring:>10.2f}{t_base:>14.2f}{t_ring / t_base:>8.2f}{t_batch:>11.2f}{t_batch / (args.batch * t_ring):>15.2f}")


if __name__ == "__main__":
    main()
