"""Many-seed study of the obstacle scenarios: penetrations at every step, settling, scaling, NaN.

Usage::

    python scripts/obstacle_study.py SCENARIO SEEDS [--set JSON] [--set-file FILE] [--chunk B] [--out FILE]

``SEEDS`` is ``A-B`` (both included), e.g. ``0-999``; ``--set`` takes a JSON
object of dotted overrides, e.g. ``'{"obstacles.safety": "off"}'``;
``--set-file`` reads one from a file (``--set`` wins on a key in both), e.g.
``scripts/moving-obstacles.json`` (two moving obstacles added to
``obstacles-moving-leader``, docs/obstacles.md). Seeds are simulated
``--chunk`` at a time as one batch (default 250).

A seed whose random start lies inside an obstacle (under explicit Euler also
one whose first step ``q_0 + dt p_0`` lies inside an obstacle at t = dt) is
refused by ``run_scenario`` (a ConfigError naming the seed and the obstacle);
the study lists such seeds and runs the others. Per seed it measures

* ``min_clearance_all_steps``: the smallest signed clearance of an alive agent to
  an obstacle surface over *every* integration step (a supervisor reads the
  state before each step and after the last), negative = inside an obstacle;
* ``settled``: the formation is formed (every leader distance within 2 % of
  d_L, every angular gap within 5 % of d) and no alive agent moves faster
  than 0.01·d_L per second relative to the leader, at every recorded frame of
  the run's last 5 s. This is the ``settled`` metric of the formation issue
  (tolerances + relative speed + hold window) with its default tolerances,
  computed here from ``formed_mask`` so that it does not depend on that
  metric having landed; the run ends long after the last obstacle, so it
  measures "settles after passing the obstacles";
* ``scaling``: the sequence of scaling events; ``expand restore shrink restore``
  is the paper's Fig. 10 sequence;
* ``finite``: every state was finite.

Prints one summary line per measure with a 95 % Wilson interval, and writes the
per-seed rows and the summary to ``--out`` (JSON) when given.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from collections import Counter

import numpy as np

from flockform.metrics.formation import formed_mask
from flockform.scenario.features.obstacle_checks import layout_problems, step_stability_warning
from flockform.obstacles import ObstacleField
from flockform.scenario.runner import ScenarioWarning, initial_state, prepare_scenario
from flockform.scenario.builtin import resolve_config
from flockform.io.atomic import atomic_write_text


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


class ClearanceMonitor:
    """Supervisor that keeps, per member, the smallest clearance and whether the state stayed finite."""

    def __init__(self, field: ObstacleField, batch: int) -> None:
        self.field = field
        self.min_clear = np.full(batch, np.inf)
        self.finite = np.ones(batch, dtype=bool)

    def __call__(self, t, state, formation):
        clear = np.where(state.alive[..., None], self.field.clearance(state.q, t), np.inf)
        self.min_clear = np.minimum(self.min_clear, clear.min(axis=(1, 2)))
        self.finite &= np.isfinite(state.q).all(axis=(1, 2)) & np.isfinite(state.p).all(axis=(1, 2))
        return state, formation, []


def settled_at_end(traj, hold_s: float = 5.0, speed_tol: float = 0.01) -> np.ndarray:
    """The settled test of the module docstring at the final frame, shape (B,)."""
    window = traj.t >= traj.t[-1] - hold_s - 1e-9
    formed = formed_mask(traj)[window]
    rel = np.linalg.norm(traj.p[window] - traj.leader_p_tracked[window][:, None, None, :], axis=-1)
    speed = np.where(traj.alive[window], rel, 0.0).max(axis=-1)
    slow = speed <= speed_tol * traj.d_L[window]
    return np.all(formed & slow, axis=0)


def run_chunk(cfg, seeds: list[int]) -> list[dict]:
    prepared = prepare_scenario(cfg, seeds)
    monitor = ClearanceMonitor(ObstacleField.from_config(cfg.obstacles), len(seeds))
    traj = prepared.simulate(supervisors=[monitor], record_every=max(1, int(round(0.5 / cfg.simulation.dt))))
    settled = settled_at_end(traj)
    formed_end = formed_mask(traj)[-1]
    rows = []
    for b, s in enumerate(seeds):
        events = [e["kind"] for e in traj.events if e.get("batch") == b and e.get("kind") in ("expand", "shrink", "restore")]
        rows.append(
            {
                "seed": s,
                "min_clearance_all_steps": float(monitor.min_clear[b]),
                "settled": bool(settled[b]),
                "formed_at_end": bool(formed_end[b]),
                "scaling": " ".join(events),
                "finite": bool(monitor.finite[b]),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("seeds", help="A-B, both included")
    ap.add_argument("--set", default="{}", help="JSON object of dotted overrides")
    ap.add_argument("--set-file", default=None, help="file holding a JSON object of dotted overrides (--set wins)")
    ap.add_argument("--chunk", type=int, default=250)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    lo, hi = (int(x) for x in args.seeds.split("-"))
    seeds = list(range(lo, hi + 1))
    overrides = json.loads(open(args.set_file, encoding="utf-8").read()) if args.set_file else {}
    overrides.update(json.loads(args.set))
    cfg = resolve_config(args.scenario, overrides)
    if cfg.failures.count or cfg.failures.events:
        raise SystemExit("this study runs without failures")
    warnings.simplefilter("ignore", ScenarioWarning)
    _, pre_warnings = layout_problems(cfg)
    t0 = time.perf_counter()
    # a seed whose random start lies inside an obstacle is refused by run_scenario (ConfigError naming it): count it apart
    field = ObstacleField.from_config(cfg.obstacles)
    start = initial_state(cfg, seeds)
    start_clear = field.clearance(start.q, 0.0).min(axis=(1, 2))
    if cfg.simulation.integrator == "euler":
        dt = cfg.simulation.dt
        start_clear = np.minimum(start_clear, field.clearance(start.q + dt * start.p, dt).min(axis=(1, 2)))
    refused = [s for s, c in zip(seeds, start_clear) if c <= 0]
    runnable = [s for s, c in zip(seeds, start_clear) if c > 0]
    rows: list[dict] = []
    for i in range(0, len(runnable), args.chunk):
        rows += run_chunk(cfg, runnable[i : i + args.chunk])
        print(f"  {len(rows)}/{len(runnable)} seeds, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    n = len(rows)
    entered = sum(r["min_clearance_all_steps"] < 0 for r in rows)
    summary = {
        "scenario": cfg.name,
        "seeds": args.seeds,
        "overrides": overrides,
        "set_file": args.set_file,
        "n": n,
        "warnings": pre_warnings + [w for w in [step_stability_warning(cfg)] if w],
        "refused_start_inside": refused,
        "entered": entered,
        "entered_ci": wilson(entered, n),
        "min_clearance": min(r["min_clearance_all_steps"] for r in rows),
        "settled": sum(r["settled"] for r in rows),
        "settled_ci": wilson(sum(r["settled"] for r in rows), n),
        "formed_at_end": sum(r["formed_at_end"] for r in rows),
        "non_finite": sum(not r["finite"] for r in rows),
        "scaling_sequences": dict(Counter(r["scaling"] for r in rows).most_common()),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    if cfg.scaling is not None and cfg.scaling.enabled:
        ok = sum(r["scaling"] == "expand restore shrink restore" for r in rows)
        summary["expand_restore_shrink_restore"] = ok
        summary["expand_restore_shrink_restore_ci"] = wilson(ok, n)
    lo_ci, hi_ci = summary["entered_ci"]
    print(f"{cfg.name} seeds {args.seeds} " + (f"--set-file {args.set_file} " if args.set_file else "") + args.set)
    print(f"  runs: {n}; refused because a random start lies inside an obstacle: {len(refused)} {refused}")
    print(f"  entered an obstacle: {entered}/{n} (95 % CI {lo_ci:.4f}-{hi_ci:.4f}); smallest clearance {summary['min_clearance']:.4g}")
    slo, shi = summary["settled_ci"]
    print(f"  settled at the end: {summary['settled']}/{n} (95 % CI {slo:.4f}-{shi:.4f}); formed at the final frame: {summary['formed_at_end']}/{n}")
    if "expand_restore_shrink_restore" in summary:
        elo, ehi = summary["expand_restore_shrink_restore_ci"]
        print(f"  expand restore shrink restore: {summary['expand_restore_shrink_restore']}/{n} (95 % CI {elo:.4f}-{ehi:.4f})")
        print(f"  sequences: {summary['scaling_sequences']}")
    print(f"  non-finite states: {summary['non_finite']}/{n}; wall time {summary['wall_s']} s")
    if args.out:
        atomic_write_text(args.out, json.dumps({"summary": summary, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
