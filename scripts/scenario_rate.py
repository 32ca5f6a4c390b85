"""How often a built-in scenario ends formed and settled, over many seeds in batched runs.

    python scripts/scenario_rate.py SCENARIO [FIRST_SEED] [COUNT] [--set KEY=VALUE ...] [--chunk CHUNK]

Prints the count formed at the final frame and the count settled at the end
(metrics keys ``formed`` and ``settled``, docs/robust.md), each with its 95 %
Wilson interval, the median and largest ``time_to_settle_s`` of the settled
seeds, and the smallest obstacle clearance over all seeds when the scenario has
obstacles. ``--set`` takes the dotted keys and TOML values of ``flockform run
--set`` (e.g. ``--set model.law='"paper"' --set shape.a_L=10``). Seeds are
simulated CHUNK at a time (default 100) in one batched call each: the metrics
hold every pair of agents at every recorded frame, so one batch of 1000 seeds
of 20 agents would need tens of GB.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import flockform as ff
from flockform.cli.run import parse_set


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials."""
    p = k / n
    d = 1 + z * z / n
    c = p + z * z / (2 * n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (c - h) / d, (c + h) / d


def _rate(label: str, k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{label} {k}/{n} (95 % Wilson CI {100 * lo:.1f}-{100 * hi:.1f} %)"


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("first", nargs="?", type=int, default=0)
    parser.add_argument("count", nargs="?", type=int, default=1000)
    parser.add_argument("--set", dest="set_", action="append", metavar="KEY=VALUE", default=[])
    parser.add_argument("--chunk", type=int, default=100)
    args = parser.parse_args(argv)
    overrides = parse_set(args.set_) or None
    name, first, count = args.scenario, args.first, args.count
    t0 = time.perf_counter()
    metrics: list[dict] = []
    law = ""
    for lo in range(first, first + count, args.chunk):
        result = ff.run_scenario(name, seeds=range(lo, min(lo + args.chunk, first + count)), overrides=overrides)
        metrics += result.metrics
        law = result.config.model.law
    parts = [_rate("formed at the end", sum(bool(m["formed"]) for m in metrics), count)]
    if "settled" in metrics[0]:
        settled = [m for m in metrics if m["settled"]]
        parts.append(_rate("settled", len(settled), count))
        if settled:
            times = np.array([m["time_to_settle_s"] for m in settled], dtype=float)
            parts.append(f"time to settle median {np.median(times):.1f} s, largest {times.max():.1f} s")
    if "min_obstacle_clearance" in metrics[0]:
        clear = min(m["min_obstacle_clearance"] for m in metrics)
        parts.append(f"smallest obstacle clearance {clear:.3f}")
    if "rings_complete" in metrics[0]:
        parts.append(f"rings complete {sum(bool(m['rings_complete']) for m in metrics)}/{count}")
    diverged = sum(m.get("status") == "diverged" for m in metrics)
    if diverged:
        parts.append(f"diverged {diverged}")
    sets = " ".join(f"--set {s}" for s in args.set_)
    print(f"{name}{' ' + sets if sets else ''} (model.law = {law}) seeds {first}-{first + count - 1}: " + "; ".join(parts) + f" ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
