"""Success rate of the multi-circle scenarios over many seeds (one batched run per scenario).

Each scenario is simulated once with all seeds as the batch axis; a seed
succeeds when every ring ends with exactly its planned count
(``rings_complete``, nearest-radius membership at the final frame).

Usage::

    .venv/bin/python scripts/ring_success.py --seeds 20 --out runs/ring_success.json
    .venv/bin/python scripts/ring_success.py --seeds 20 --set rings.init=annulus --set rings.action=piecewise

The JSON written (atomically) records the version, the resolved config of each
scenario, the seeds and every seed's ring metrics.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from flockform import __version__, run_scenario
from flockform.cli.app import BadInput
from flockform.cli.run import parse_set

SCENARIOS = ("multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon")
KEYS = ("seed", "final_ring_counts", "rings_complete", "time_rings_complete_s", "formed", "min_adjacent_distance_ratio", "min_adjacent_distance_ratio_all_frames", "final_min_adjacent_distance_ratio", "final_ring_radius_max_error")


def _write_atomic(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2)
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0 … n−1 (default 20)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--scenario", action="append", choices=SCENARIOS, help="default: all three")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="dotted config override, repeatable")
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write")
    args = ap.parse_args()
    if args.seeds < 1:
        raise SystemExit("--seeds must be >= 1")
    try:
        overrides = parse_set(args.set)
    except BadInput as err:
        raise SystemExit(str(err)) from None
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    report = {"version": __version__, "overrides": overrides, "seeds": seeds, "scenarios": {}}
    for name in args.scenario or SCENARIOS:
        t0 = time.perf_counter()
        res = run_scenario(name, seeds=seeds, overrides=overrides)
        wall = time.perf_counter() - t0
        ok = [m["seed"] for m in res.metrics if m["rings_complete"]]
        worst = float(np.min([m["min_adjacent_distance_ratio"] for m in res.metrics]))
        worst_all = float(np.min([m["min_adjacent_distance_ratio_all_frames"] for m in res.metrics]))
        print(f"{name}: rings complete for {len(ok)}/{len(seeds)} seeds ({100 * len(ok) / len(seeds):.0f} %), seeds {ok}; "
              f"planned {res.metrics[0]['planned_ring_counts']}; worst min adjacent/d {worst:.3f} for t >= {res.config.rings.settled_after_s:g} s, "
              f"{worst_all:.3f} over all frames; batch wall time {wall:.1f} s")
        report["scenarios"][name] = {
            "config": res.config.model_dump(mode="json"),
            "success_rate": len(ok) / len(seeds),
            "successful_seeds": ok,
            "wall_time_s": wall,
            "members": [{k: m[k] for k in KEYS} for m in res.metrics],
        }
    if args.out is not None:
        _write_atomic(args.out, report)


if __name__ == "__main__":
    main()
