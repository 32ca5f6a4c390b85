"""How often a built-in scenario ends formed, over many seeds in one batched run.

    python scripts/scenario_rate.py SCENARIO [FIRST_SEED] [COUNT] ['{"dotted.key": value}'] [CHUNK]

Prints the count formed at the final frame with its 95 % Wilson interval, and the
smallest obstacle clearance over all seeds when the scenario has obstacles. Seeds
are simulated CHUNK at a time (default 100) in one batched call each: the metrics
hold every pair of agents at every recorded frame, so one batch of 1000 seeds of
20 agents would need tens of GB.
"""

from __future__ import annotations

import json
import math
import sys
import time

import flockform as ff


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials."""
    p = k / n
    d = 1 + z * z / n
    c = p + z * z / (2 * n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (c - h) / d, (c + h) / d


def main(argv: list[str]) -> None:
    name = argv[0]
    first = int(argv[1]) if len(argv) > 1 else 0
    count = int(argv[2]) if len(argv) > 2 else 1000
    overrides = json.loads(argv[3]) if len(argv) > 3 and argv[3] else None
    chunk = int(argv[4]) if len(argv) > 4 else 100
    t0 = time.perf_counter()
    metrics: list[dict] = []
    for lo in range(first, first + count, chunk):
        metrics += ff.run_scenario(name, seeds=range(lo, min(lo + chunk, first + count)), overrides=overrides).metrics
    k = sum(bool(m["formed"]) for m in metrics)
    lo, hi = wilson(k, count)
    line = f"{name} seeds {first}-{first + count - 1}: formed at the end {k}/{count} (95 % Wilson CI {100 * lo:.1f}-{100 * hi:.1f} %)"
    if "settled" in metrics[0]:
        s = sum(bool(m["settled"]) for m in metrics)
        slo, shi = wilson(s, count)
        line += f"; settled {s}/{count} ({100 * slo:.1f}-{100 * shi:.1f} %)"
    if "min_obstacle_clearance" in metrics[0]:
        line += f"; smallest obstacle clearance {min(m['min_obstacle_clearance'] for m in metrics):.3f}"
    if "rings_complete" in metrics[0]:
        line += f"; rings complete {sum(bool(m['rings_complete']) for m in metrics)}/{count}"
    print(line + f" ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
