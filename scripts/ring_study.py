"""Settled rate of the multi-circle methods over many seeds (batched runs), with 95 % Wilson intervals.

Every (variant, scenario) pair is run over the seeds in batches of ``--chunk``
members on the compiled α term (``simulation.backend = "numba"``). A variant is
a named set of config overrides (``VARIANTS``); each names what it changes.
A seed counts as settled when ``rings_settled`` holds (docs/multicircle.md,
"Metrics"): counts, radii, per-ring spacing and speed within tolerance from
``time_to_settle_s`` to the end of the run, for at least ``rings.hold_s``.

Usage::

    # tune on seeds that are not reported
    .venv/bin/python scripts/ring_study.py --variant robust --first-seed 1000000 --seeds 200
    # the docs' table: seeds 0–999 of each scenario
    .venv/bin/python scripts/ring_study.py --variant paper --variant robust --variant authors --seeds 1000 --out runs/ring_study.json
    # the same work split over processes (one --scenario each), then one table from their JSON files
    .venv/bin/python scripts/ring_study.py --table-from runs/split_*.json

Every batch member is simulated exactly as a run of that seed alone, so the
chunk size and the split change no number.

The JSON written (atomically) records the version, each variant's overrides,
the resolved config, the seeds and per-seed metrics; the table printed last is
the Markdown of docs/multicircle.md.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from flockform import __version__, run_scenario
from flockform.cli.app import BadInput
from flockform.cli.run import parse_set
from flockform.io.atomic import atomic_write_text
from flockform.scenario.features.rings_config import robust_ring_overrides

TABLE3 = ("multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon")
AUTHORS = ("multi-circle-triangle-authors", "multi-circle-pentagon-authors", "multi-circle-hexagon-authors", "authors-multi-circle-3-14-25-36")

ROBUST = robust_ring_overrides()  # what model.law = "robust" sets in a [rings] scenario for semi-implicit Euler, key by key
LAW = {"model.law": "robust"}  # the switch itself: the gains for the scenario's integrator
EULER = {"simulation.integrator": "euler"}
#: the Euler gains of model.law = "robust" set key by key (leads that change one of them)
EULER_SPLIT = ROBUST | EULER | {"gains.c2_gamma": 3.0, "model.c2_gamma_tangential": 1.0}

#: name -> (scenarios, overrides, what it is)
VARIANTS: dict[str, tuple[tuple[str, ...], dict, str]] = {
    "paper": (TABLE3, {}, "the paper's method: eq. 10 switching from N(0, 60²)"),
    "paper-piecewise": (TABLE3, {"rings.action": "piecewise"}, "eq. 9 without switching, from N(0, 60²)"),
    "authors-action-normal": (TABLE3, {"rings.action": "authors", "rings.cutoffs": "authors"}, "the authors' fixed action and cut-offs, from N(0, 60²)"),
    "ranked-paper-gains": (TABLE3, {"rings.action": "ranked"}, "ranked own-ring action, Table 3 gains (c2γ as printed)"),
    "ranked-own-slope": (TABLE3, ROBUST | {"rings.slope": "own"}, "robust, but each ring's own slope a_σL/d_αLk"),
    "ranked-initial": (TABLE3, ROBUST | {"rings.assignment": "initial"}, "robust, but the ranks of t = 0 kept (no re-ranking)"),
    "ranked-symmetric-levels": (TABLE3, ROBUST | {"shape.b_L": 3.0}, "robust, but a_L = b_L = 3 as in Table 3's scenarios"),
    "ranked-c2g-2": (TABLE3, ROBUST | {"gains.c2_gamma": 2.0}, "robust with c2γ = 2"),
    "robust": (TABLE3, LAW, "model.law = robust (semi-implicit): ranked own-ring action, shared slope, c2γ = 1, b_L = 2 a_L = 6"),
    "robust-uniform": (TABLE3, LAW | {"initial.kind": "uniform"}, "robust from a uniform start of the same std (60)"),
    "robust-euler": (TABLE3, LAW | EULER, "model.law = robust with explicit Euler: the Euler gains (split damping 3/1, c1α capped by the α-mode bound)"),
    "robust-euler-semi-gains": (TABLE3, LAW | EULER | {"rings.robust_gains": "semi-implicit"}, "explicit Euler with the semi-implicit robust gains (the old behaviour)"),
    "robust-euler-c2g-3": (TABLE3, ROBUST | EULER | {"gains.c2_gamma": 3.0}, "explicit Euler, semi-implicit robust gains but isotropic c2γ = 3"),
    "robust-euler-c2g-5": (TABLE3, ROBUST | EULER | {"gains.c2_gamma": 5.0}, "explicit Euler, semi-implicit robust gains but isotropic c2γ = 5"),
    "robust-euler-c1a-3-c2g-3": (TABLE3, ROBUST | EULER | {"gains.c2_gamma": 3.0, "gains.c1_alpha": 3.0}, "explicit Euler, isotropic c2γ = 3 and c1α = 3"),
    "robust-euler-split-c1a-2": (TABLE3, EULER_SPLIT | {"gains.c1_alpha": 2.0}, "explicit Euler, split damping 3/1, c1α = 2 on every geometry"),
    "robust-euler-split-only": (TABLE3, EULER_SPLIT, "explicit Euler, split damping 3/1, Table 3's c1α"),
    "robust-euler-margin-0.5": (TABLE3, LAW | EULER | {"rings.euler_margin": 0.5}, "model.law = robust with explicit Euler, c1α at half the α-mode bound"),
    "authors": (AUTHORS, {}, "the authors' variant as published: their action, cut-offs, start"),
    "authors-eq12-cutoffs": (AUTHORS, {"rings.cutoffs": "eq12"}, "authors' variant with eq. 12 cut-offs"),
    "authors-own-slope": (AUTHORS, {"rings.slope": "own"}, "authors' variant with a per-ring slope 1/d_Li"),
    "authors-eq9-action": (AUTHORS, {"rings.action": "piecewise", "rings.cutoffs": "eq12"}, "authors' start with the eq. 9 action (bump, amplitudes, per-ring slope)"),
    "authors-area-start": (AUTHORS, {"rings.annulus_radius": "area", "rings.min_distance": 0.0}, "authors' variant, start uniform by area, no minimum distance"),
    "authors-normal-start": (AUTHORS, {"rings.init": "normal"}, "authors' action and cut-offs from N(0, 60²)"),
    "authors-robust": (AUTHORS, ROBUST, "the robust method on the authors' scenarios (their start)"),
}

KEYS = ("seed", "final_ring_counts", "rings_complete", "formed", "rings_settled", "time_to_settle_s", "min_adjacent_distance_ratio_after_settle", "min_adjacent_distance_ratio")


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a rate k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def run_one(scenario: str, overrides: dict, seeds: list[int], chunk: int):
    """Run one scenario over ``seeds`` in batches; yield (metrics so far, resolved config, wall seconds) after each batch."""
    overrides = {"simulation.backend": "numba"} | overrides
    t0 = time.perf_counter()
    out = []
    for k in range(0, len(seeds), chunk):
        res = run_scenario(scenario, seeds=seeds[k : k + chunk], overrides=overrides)
        out.extend({key: m[key] for key in KEYS} for m in res.metrics)
        yield out, res.config.model_dump(mode="json"), time.perf_counter() - t0


def summary(metrics: list[dict], t_limit: float) -> dict:
    """Counts, rates and Wilson intervals of one run set."""
    n = len(metrics)
    settled = [m for m in metrics if m["rings_settled"] and m["time_to_settle_s"] <= t_limit]
    complete = sum(bool(m["rings_complete"]) for m in metrics)
    after = [m["min_adjacent_distance_ratio_after_settle"] for m in settled]
    times = [m["time_to_settle_s"] for m in settled]
    lo, hi = wilson(len(settled), n)
    return {
        "n": n,
        "settled": len(settled),
        "rate": len(settled) / n,
        "wilson95": [lo, hi],
        "complete": complete,
        "worst_min_adjacent_after_settle": min(after) if after else None,
        "median_time_to_settle_s": float(np.median(times)) if times else None,
        "max_time_to_settle_s": max(times) if times else None,
        "unsettled_seeds": [m["seed"] for m in metrics if m not in settled][:20],
    }


HEADER = ("| variant | scenario | rings settled ≤ {t:g} s | 95 % Wilson | rings complete at the end | time to settle median / max [s] | "
          "min adjacent / d after settling | wall [s] |\n| --- | --- | --- | --- | --- | --- | --- | --- |")


def table_row(run: dict) -> str:
    """The Markdown row of one (variant, scenario) run of the JSON report."""
    s = run["summary"]
    lo, hi = s["wilson95"]
    worst = "–" if s["worst_min_adjacent_after_settle"] is None else f"{s['worst_min_adjacent_after_settle']:.3f}"
    med = "–" if s["median_time_to_settle_s"] is None else f"{s['median_time_to_settle_s']:.0f} / {s['max_time_to_settle_s']:.0f}"
    return (f"| {run['variant']} | {run['scenario']} | {s['settled']}/{s['n']} ({100 * s['rate']:.1f} %) | {100 * lo:.1f}–{100 * hi:.1f} % | "
            f"{s['complete']}/{s['n']} | {med} | {worst} | {run['wall_s']:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS), help="repeatable; default: paper and robust")
    ap.add_argument("--scenario", action="append", help="restrict to these scenarios of the variant (repeatable)")
    ap.add_argument("--seeds", type=int, default=1000, help="seeds first … first + n − 1 (default 1000)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=250, help="batch members per run (memory), default 250")
    ap.add_argument("--t-limit", type=float, default=200.0, help="settled counts only with time_to_settle_s <= this (default 200)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra dotted override for every run, repeatable")
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write")
    ap.add_argument("--table-from", nargs="+", type=Path, default=None, metavar="JSON", help="print the table of earlier --out files and exit")
    ap.add_argument("--common-seeds", action="store_true", help="with --table-from: count every run over the seeds all of them hold (for side-by-side effects)")
    args = ap.parse_args()
    if args.table_from:
        runs = [run for path in args.table_from for run in json.loads(path.read_text(encoding="utf-8"))["runs"]]
        order = list(VARIANTS)
        scen = list(TABLE3 + AUTHORS)
        runs.sort(key=lambda r: (order.index(r["variant"]) if r["variant"] in order else len(order), scen.index(r["scenario"]) if r["scenario"] in scen else len(scen)))
        t_limit = json.loads(args.table_from[0].read_text(encoding="utf-8"))["t_limit_s"]
        if args.common_seeds:
            common = set.intersection(*({m["seed"] for m in r["per_seed"]} for r in runs))
            for r in runs:
                r["summary"] = summary([m for m in r["per_seed"] if m["seed"] in common], t_limit)
        print(HEADER.format(t=t_limit))
        print("\n".join(table_row(r) for r in runs))
        return
    if args.seeds < 1 or args.chunk < 1:
        raise SystemExit("--seeds and --chunk must be >= 1")
    try:
        extra = parse_set(args.set)
    except BadInput as err:
        raise SystemExit(str(err)) from None
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    report = {"version": __version__, "seeds": [seeds[0], seeds[-1]], "t_limit_s": args.t_limit, "extra_overrides": extra, "runs": []}
    rows = []
    for name in args.variant or ["paper", "robust"]:
        scenarios, overrides, what = VARIANTS[name]
        for scen in scenarios:
            if args.scenario and scen not in args.scenario:
                continue
            for metrics, cfg, wall in run_one(scen, overrides | extra, seeds, args.chunk):
                # the JSON is rewritten after every batch: an interrupted study keeps seeds first … first + k − 1
                run = {"variant": name, "what": what, "scenario": scen, "overrides": overrides | extra, "config": cfg, "wall_s": wall,
                       "complete": len(metrics) == len(seeds), "summary": summary(metrics, args.t_limit), "per_seed": metrics}
                if args.out is not None:
                    atomic_write_text(args.out, json.dumps(report | {"runs": report["runs"] + [run]}, indent=1))
            report["runs"].append(run)
            row = table_row(run)
            rows.append(row)
            print(row, flush=True)
    print("\n" + HEADER.format(t=args.t_limit))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
