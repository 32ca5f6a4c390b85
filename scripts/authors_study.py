"""The authors' law beside the paper's: the numbers of docs/authors.md, batched over seeds.

Three studies, each for ``model.law = "paper"`` and ``"authors"`` (explicit
Euler, dt = 0.1):

``polygon``
    The built-in ``authors-polygon-failures`` (fixed start, five listed
    failures), then the same parameters over ``--seeds`` seeds with starts
    ~ N(0, 10²) and five random failures in [25, 100] s at least 12 s apart.
    A run *settles* when at the final time every surviving agent is at d_L
    from the leader to ``1e-9`` and its speed relative to the leader is below
    ``1e-6``.
``chatter``
    N = 8, no failures, leader at rest, 120 s, over ``--seeds`` seeds, for the
    authors' polygon parameters and for the paper's Sec. III-B gains: the
    ``formed`` rate at the final time (flockform.metrics.formation.formed_mask: every
    agent within 2 % of d_L, every angular gap within 5 % of d) and the chatter
    amplitude, the largest |‖q_i − q_r‖ − d_L| over the last 20 s (median and
    maximum over seeds); also the paper's law with only the α or only the
    leader sigmoid switched to the authors'. Uses the fused kernel.
``obstacles``
    ``authors-obstacles`` over ``--seeds`` seeds: seeds whose minimum obstacle
    clearance stays > 0.
``scaling``
    ``authors-size-scaling`` over ``--seeds`` seeds, for each law and each
    size-scaling supervisor: the authors' (``scaling.supervisor = "authors"``,
    the scenario's) and flockform's with the scenario's former settings
    (``FLOCKFORM_SUPERVISOR``: one 10 s hold, rule ``obstacle``). Rates of
    seeds whose minimum clearance stays > 0 and of seeds that *expand then
    shrink* (an ``expand`` event followed, later, by a ``shrink`` event).

Rates carry a 95 % Wilson interval. Usage::

    python scripts/authors_study.py polygon   [--seeds 1000]
    python scripts/authors_study.py chatter   [--seeds 1000]
    python scripts/authors_study.py obstacles [--seeds 1000] [--first-seed 0] [--set key=value ...]
    python scripts/authors_study.py scaling   [--seeds 1000] [--first-seed 0] [--set key=value ...]
"""

from __future__ import annotations

import argparse
import math
import time
import tomllib

import numpy as np

import flockform as ff
from flockform.engine.fused import simulate_fused
from flockform.law import LAWS, LawOptions
from flockform.leader import Stationary
from flockform.metrics.formation import formed_mask
from flockform.params import BatchParams
from flockform.scenario.runner import initial_state, run_scenario
from flockform.scenario.builtin import get_config

LAW_NAMES = ("paper", "authors")
DIST_TOL, SPEED_TOL = 1e-9, 1e-6
#: flockform's supervisor with the settings authors-size-scaling used before it had the authors' one.
FLOCKFORM_SUPERVISOR = {"scaling.supervisor": "flockform", "scaling.hold_s": 10.0, "scaling.rule": "obstacle"}


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of the rate k/n."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def rate(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {k / n:.3f} [95 % CI {lo:.3f}, {hi:.3f}]"


def settled(traj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per member: settled flag, worst |‖q_i − q_r‖ − d_L| and worst ‖p_i − p_r‖ of the survivors at the final frame."""
    alive = traj.alive[-1]
    dist = np.linalg.norm(traj.q[-1] - traj.leader_q[-1], axis=-1)
    err = np.where(alive, np.abs(dist - traj.d_L[-1][:, None]), 0.0).max(axis=1)
    speed = np.where(alive, np.linalg.norm(traj.p[-1] - traj.leader_p_tracked[-1], axis=-1), 0.0).max(axis=1)
    return (err < DIST_TOL) & (speed < SPEED_TOL), err, speed


def polygon(seeds: int) -> None:
    print("## authors-polygon-failures: fixed start and failure schedule, explicit Euler, dt = 0.1")
    print("| law | survivors | max abs(dist − d_L) | max relative speed | settled |")
    print("|---|---|---|---|---|")
    for law in LAW_NAMES:
        res = run_scenario("authors-polygon-failures", overrides={"model.law": law})
        ok, err, speed = settled(res.trajectory)
        print(f"| {law} | {int(res.trajectory.alive[-1, 0].sum())} | {err[0]:.2e} | {speed[0]:.2e} | {bool(ok[0])} |")
    random = {"initial": {"kind": "normal"}, "agents.init_std": 10.0, "failures.events": [], "failures.count": 5,
              "failures.window": [25.0, 100.0], "failures.min_separation": 12.0}
    print(f"\n## same parameters, seeds 0..{seeds - 1}: starts ~ N(0, 10²), 5 random failures in [25, 100] s, 12 s apart")
    print("| law | settled (dist < 1e-9, speed < 1e-6) | median dist error | median speed | time [s] |")
    print("|---|---|---|---|---|")
    for law in LAW_NAMES:
        t0 = time.perf_counter()
        res = run_scenario("authors-polygon-failures", seeds=range(seeds), overrides=random | {"model.law": law})
        ok, err, speed = settled(res.trajectory)
        print(f"| {law} | {rate(int(ok.sum()), seeds)} | {np.median(err):.2e} | {np.median(speed):.2e} | {time.perf_counter() - t0:.0f} |")
        if law == "authors" and not ok.all():
            bad = np.flatnonzero(~ok)
            print(f"|  | not settled: seeds {bad[:10].tolist()}{' …' if bad.size > 10 else ''}; their dist errors "
                  f"{np.round(err[bad[:5]], 3).tolist()} |  |  |  |")


def _chatter_runs(name: str, overrides: dict, seeds: int) -> None:
    cfg = get_config(name, overrides)
    state = initial_state(cfg, range(seeds))
    params = BatchParams.from_params(cfg.controller_params, batch=seeds)
    variants = {name: LAWS[name] for name in LAW_NAMES} | {
        "paper + authors' alpha_sigmoid": LawOptions(alpha_sigmoid="authors"),
        "paper + authors' leader_sigmoid": LawOptions(leader_sigmoid="authors"),
    }
    for law, options in variants.items():
        t0 = time.perf_counter()
        traj = simulate_fused(state, params, Stationary(np.zeros(2)), t_final=cfg.simulation.t_final, dt=0.1,
                              integrator="euler", record_every=10, law=options)
        formed = formed_mask(traj)[-1]
        last = traj.t >= traj.t[-1] - 20.0 - 1e-9
        dist = np.linalg.norm(traj.q[last] - traj.leader_q[last][:, None, None, :], axis=-1)
        amp = np.abs(dist - traj.d_L[last][..., None]).max(axis=(0, 2))
        print(f"| {cfg.name} gains | {law} | {rate(int(formed.sum()), seeds)} | {np.median(amp):.2e} | {amp.max():.2e} | "
              f"{time.perf_counter() - t0:.0f} |")


def chatter(seeds: int) -> None:
    print(f"## explicit Euler, dt = 0.1, N = 8, no failures, leader at rest, 120 s, seeds 0..{seeds - 1} (starts ~ N(0, 10²))")
    print("| parameters | law | formed at 120 s | chatter amplitude, median | chatter amplitude, max | time [s] |")
    print("|---|---|---|---|---|---|")
    common = {"initial": {"kind": "normal"}, "agents.init_std": 10.0, "simulation.t_final": 120.0, "failures.count": 0, "failures.events": []}
    _chatter_runs("authors-polygon-failures", common, seeds)
    _chatter_runs("polygon-failures", common, seeds)


def obstacles(seeds: int, extra: dict, first: int = 0) -> None:
    print(f"## authors-obstacles, seeds {first}..{first + seeds - 1}{', ' + str(extra) if extra else ''}")
    print("| law | min clearance > 0 | smallest clearance | formed at the end | time [s] |")
    print("|---|---|---|---|---|")
    for law in LAW_NAMES:
        t0 = time.perf_counter()
        res = run_scenario("authors-obstacles", seeds=range(first, first + seeds), overrides=extra | {"model.law": law})
        clear = np.array([m["min_obstacle_clearance"] for m in res.metrics])
        formed = sum(m["formed"] for m in res.metrics)
        print(f"| {law} | {rate(int((clear > 0).sum()), seeds)} | {clear.min():.3f} | {formed}/{seeds} | {time.perf_counter() - t0:.0f} |")


def expand_then_shrink(events: list[dict]) -> bool:
    """Whether an ``expand`` event comes before a ``shrink`` event."""
    expands = [e["time_s"] for e in events if e["kind"] == "expand"]
    return bool(expands) and any(e["kind"] == "shrink" and e["time_s"] > min(expands) for e in events)


def scaling(seeds: int, extra: dict, first: int = 0) -> None:
    print(f"## authors-size-scaling, seeds {first}..{first + seeds - 1}{', ' + str(extra) if extra else ''}")
    print("| supervisor | law | min clearance > 0 | expand then shrink | smallest clearance | formed at the end | "
          "expands, median | shrinks, median | time [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for supervisor, settings in (("authors", {}), ("flockform", FLOCKFORM_SUPERVISOR)):
        for law in LAW_NAMES:
            t0 = time.perf_counter()
            res = run_scenario("authors-size-scaling", seeds=range(first, first + seeds), overrides=settings | extra | {"model.law": law})
            clear = np.array([m["min_obstacle_clearance"] for m in res.metrics])
            formed = sum(m["formed"] for m in res.metrics)
            order = sum(expand_then_shrink(m["scaling_events"]) for m in res.metrics)
            n_exp = [sum(e["kind"] == "expand" for e in m["scaling_events"]) for m in res.metrics]
            n_shr = [sum(e["kind"] == "shrink" for e in m["scaling_events"]) for m in res.metrics]
            print(f"| {supervisor} | {law} | {rate(int((clear > 0).sum()), seeds)} | {rate(order, seeds)} | {clear.min():.3f} | "
                  f"{formed}/{seeds} | {np.median(n_exp):g} | {np.median(n_shr):g} | {time.perf_counter() - t0:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=["polygon", "chatter", "obstacles", "scaling"])
    ap.add_argument("--seeds", type=int, default=1000, help="seeds 0..S-1 (default 1000)")
    ap.add_argument("--first-seed", type=int, default=0, help="obstacles, scaling: first seed (tuning runs use >= 1000000)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="obstacles, scaling: a dotted override, TOML value")
    args = ap.parse_args()
    extra = {k: tomllib.loads(f"v = {v}")["v"] for k, v in (s.split("=", 1) for s in args.set)}
    print(f"flockform {ff.__version__}: python scripts/authors_study.py {args.study} --seeds {args.seeds}"
          + (f" --first-seed {args.first_seed}" if args.first_seed else "") + "".join(f" --set {s}" for s in args.set) + "\n")
    if args.study == "polygon":
        polygon(args.seeds)
    elif args.study == "chatter":
        chatter(args.seeds)
    elif args.study == "obstacles":
        obstacles(args.seeds, extra, args.first_seed)
    else:
        scaling(args.seeds, extra, args.first_seed)


if __name__ == "__main__":
    main()
