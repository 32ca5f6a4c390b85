"""N = 1000 under the robust law: settled count and each seed's time to settle (docs/robust.md, "N = 1000").

One case of ``flockform study formed`` (:func:`flockform.formed_study.case_config`,
:func:`flockform.formed_study.run_case`: the fused cell-list kernel from
N = 192 on), with optional dotted overrides of the robust bundle. Frames are
kept every ``--record-every`` steps (default 10, every 1 s; the study's own
value is 5, every 0.5 s, which :func:`~flockform.formed_study.run_case`
holds in memory by running the seeds in chunks).

Usage::

    python scripts/robust_n1000.py N INTEGRATOR START:END T_FINAL [KEY=VALUE ...]
        [--leader-speed V] [--record-every K] [--out SEEDS.csv] [--trace] [--closest-windows T1,T2,...]
        [--close-passes T_END] [--arrival T_END] [--consensus-modes T_END]
    python scripts/robust_n1000.py --combine SEEDS.csv [SEEDS.csv ...] [--table-out DIR]

``--out`` writes one row per seed (seed, time_to_settle_s, closest_pair_ratio,
nan) together with the case (``# case`` line), so a 1000-seed case can run
in pieces; ``--combine`` pools such files of one case into the row that
``flockform study formed`` writes (settled, 95 % Wilson interval, median and
p90 time to settle, closest pair, runs below 0.5 d, NaN runs) and, with
``--table-out``, writes ``formed.csv`` and ``formed.md`` there.

``--closest-windows T1,T2,...`` prints, for each seed, the closest pair (× d)
in each window [T, T + 5 s] (one run per window, each tracking the closest
pair from T on with the fused kernel).

``--close-passes T_END`` records every step up to ``T_END`` and prints, for
each seed, every pair that comes closer than 0.5 d after 5 s (first step
only): time, distance, both agents' distances to the leader at the start and
then, and their relative speed.

``--arrival T_END`` records every step up to ``T_END`` and prints, every
0.5 s, the closest pair over the seeds, how many runs have a pair below
0.5 d at that step, the median of the runs' closest pairs (× d), and how
far the fastest agent moves relative to the leader in one step (× r).

``--consensus-modes T_END`` prints, every 0.5 s up to ``T_END``, the median
and the largest over the seeds of ``dt c2α λ_max``: ``λ_max`` is the largest
eigenvalue of the Laplacian of the α neighbour graph weighted by the
``a_ij = ρ_h(‖q_j − q_i‖_σ / r_α)`` of eq. 6, so ``1 − dt c2α λ_max`` is the
factor by which one step of eq. 3 scales the fastest mode of the consensus
term of eq. 4 (undamped from 2 on).

``--trace`` prints, every 25 s, each seed's largest angular gap (× d), the
number of gaps wider than the α range r, the largest relative radius error and
the fastest speed relative to the leader.

e.g. ``python scripts/robust_n1000.py 1000 semi-implicit 1000000:1000016 300 model.c2_gamma_tangential=0.05``
"""

from __future__ import annotations

import argparse
import csv
import json
import time

import numpy as np

from flockform.formed_study import CaseResult, case_config, results_csv, results_markdown, run_case
from flockform.io.atomic import atomic_write_text, ensure_dir
from flockform.geometry import interaction_range, polygon_spacing
from flockform.metrics.formation import adjacent_distances, closest_pair_per_frame, leader_distances, relative_speed_max


def run_fused(cfg, seeds, t_final: float, record_every: int, **extra):
    """The study's case ``cfg`` for ``seeds`` with the fused kernel up to ``t_final``; ``extra`` goes to ``simulate_fused``."""
    from flockform.engine.fused import simulate_fused
    from flockform.formation import Formation
    from flockform.params import BatchParams
    from flockform.scenario.runner import build_leader, initial_state

    sim, B = cfg.simulation, len(seeds)
    return simulate_fused(
        initial_state(cfg, seeds), BatchParams.from_params(cfg.controller_params, batch=B), build_leader(cfg.leader),
        t_final=t_final, dt=sim.dt, integrator=sim.integrator, formation=Formation.uniform(B, cfg.shape.d_L, cfg.agents.n),
        record_every=record_every, law=cfg.model.options, **extra,
    )


def trace(cfg, seeds) -> None:
    """Print the largest gap, radius error and relative speed of each seed every 25 s."""
    n, sim = cfg.agents.n, cfg.simulation
    tr = run_fused(cfg, seeds, sim.t_final, int(round(25.0 / sim.dt)))
    d = float(polygon_spacing(n, cfg.shape.d_L))
    r = float(interaction_range(d, cfg.shape.kappa))
    q_r = np.broadcast_to(tr.leader_q[:, None, :], tr.q.shape[:2] + (tr.q.shape[-1],))
    radius = leader_distances(tr.q, q_r, tr.alive)
    gaps = adjacent_distances(tr.q, tr.alive, "angular", q_r)
    speed = relative_speed_max(tr)
    for b, seed in enumerate(seeds):
        print(f"seed {seed}")
        for j, t in enumerate(tr.t):
            err = np.abs(radius[j, b] - cfg.shape.d_L).max() / cfg.shape.d_L
            wide = int(np.sum(gaps[j, b] > r))
            print(
                f"  t={t:5.0f} s  largest gap {np.nanmax(gaps[j, b]) / d:7.2f} d  gaps wider than r: {wide:4d}  "
                f"radius error {100 * err:.4f} %  fastest {speed[j, b]:.4f} m/s"
            )


def closest_windows(cfg, seeds, starts) -> None:
    """Print each seed's closest pair (× d) in every window [T, T + 5 s] of ``starts``."""
    n, sim = cfg.agents.n, cfg.simulation
    d = float(polygon_spacing(n, cfg.shape.d_L))
    for start in starts:
        end = min(start + 5.0, sim.t_final)
        closest = np.empty(len(seeds))
        run_fused(cfg, seeds, end, int(round(end / sim.dt)), closest_pair_after=start, closest_pair_out=closest)
        for seed, c in zip(seeds, closest):
            print(f"seed {seed}: closest pair in [{start:g}, {end:g}] s = {c / d:.3f} d", flush=True)


def close_passes(cfg, seeds, t_end: float) -> None:
    """Print every pair of each seed closer than 0.5 d between 5 s and ``t_end`` (first step of each pair)."""
    from scipy.spatial import cKDTree

    d = float(polygon_spacing(cfg.agents.n, cfg.shape.d_L))
    tr = run_fused(cfg, seeds, t_end, 1)
    radius = np.linalg.norm(tr.q - tr.leader_q[:, None, None, :], axis=-1)
    for b, seed in enumerate(seeds):
        seen = set()
        for k in np.flatnonzero(tr.t >= 5.0 - 1e-9):
            for i, j in cKDTree(tr.q[k, b]).query_pairs(0.5 * d, output_type="ndarray"):
                if (i, j) in seen:
                    continue
                seen.add((i, j))
                gap = np.linalg.norm(tr.q[k, b, i] - tr.q[k, b, j]) / d
                speed = np.linalg.norm(tr.p[k, b, i] - tr.p[k, b, j])
                print(
                    f"seed {seed}: t = {tr.t[k]:5.1f} s, agents {i} and {j} at {gap:.3f} d; to the leader "
                    f"{radius[0, b, i]:.2f} and {radius[0, b, j]:.2f} m at the start, {radius[k, b, i]:.4f} and "
                    f"{radius[k, b, j]:.4f} m then; relative speed {speed:.3f} m/s",
                    flush=True,
                )
        print(f"seed {seed}: {len(seen)} pairs closer than 0.5 d in [5, {t_end:g}] s", flush=True)


def write_seeds(path: str, case: dict, seeds, tts, closest, nan) -> None:
    """Write the per-seed outcomes of one case (atomically) as CSV with a ``# case`` JSON line."""
    lines = ["# case " + json.dumps(case, sort_keys=True), "seed,time_to_settle_s,closest_pair_ratio,nan"]
    lines += [f"{s},{t!r},{c!r},{int(x)}" for s, t, c, x in zip(seeds, tts.tolist(), closest.tolist(), nan.tolist())]
    atomic_write_text(path, "\n".join(lines) + "\n")


def combine(paths, table_out: str | None) -> None:
    """Pool per-seed files of one case into the study's table row (and files with ``table_out``)."""
    cases, rows = set(), {}
    for path in paths:
        with open(path) as fh:
            first = fh.readline()
            cases.add(first.removeprefix("# case ").strip())
            for r in csv.DictReader(fh):
                rows[int(r["seed"])] = (float(r["time_to_settle_s"]), float(r["closest_pair_ratio"]), bool(int(r["nan"])))
    if len(cases) != 1:
        raise SystemExit(f"--combine: files of different cases: {sorted(cases)}")
    case = json.loads(cases.pop())
    variant = case.pop("variant", None)
    seeds = sorted(rows)
    tts, closest, nan = (np.array([rows[s][i] for s in seeds]) for i in range(3))
    result = CaseResult.from_runs(case, tts, closest, nan.astype(bool))
    starts = [s for s in seeds if s - 1 not in rows]
    ends = [s + 1 for s in seeds if s + 1 not in rows]
    print("seeds " + ", ".join(f"{a}:{b}" for a, b in zip(starts, ends)), f"variant {variant}" if variant else "")
    print(results_markdown([result]), end="")
    if table_out:
        out = ensure_dir(table_out)
        atomic_write_text(out / "formed.csv", results_csv([result]))
        atomic_write_text(out / "formed.md", results_markdown([result]))


def arrival(cfg, seeds, t_end: float) -> None:
    """Print, every 0.5 s up to ``t_end``, the closest pair over the seeds, the runs with a pair below 0.5 d, the median closest pair (× d) and the step length of the fastest agent (× r)."""
    d = float(polygon_spacing(cfg.agents.n, cfg.shape.d_L))
    r = float(interaction_range(d, cfg.shape.kappa))
    tr = run_fused(cfg, seeds, t_end, 1)
    every = int(round(0.5 / cfg.simulation.dt))
    frames = range(0, len(tr.t), every)
    pairs = closest_pair_per_frame(tr.q[::every], tr.alive[::every]) / d  # (frames, seeds)
    for closest, k in zip(pairs, frames):
        step = np.linalg.norm(tr.p[k] - tr.leader_p[k], axis=-1).max() * cfg.simulation.dt / r
        print(
            f"t = {tr.t[k]:5.1f} s: closest pair {closest.min():.3f} d, runs below 0.5 d {int(np.sum(closest < 0.5)):4d} of {len(seeds)}, "
            f"median closest {np.median(closest):.3f} d, fastest agent's step {step:.1f} r",
            flush=True,
        )


def consensus_modes(cfg, seeds, t_end: float) -> None:
    """Print, every 0.5 s up to ``t_end``, the median and largest ``dt c2α λ_max`` over the seeds (module docstring)."""
    from scipy.sparse import coo_matrix, diags
    from scipy.sparse.linalg import eigsh
    from scipy.spatial import cKDTree

    from flockform.potentials import rho_h, sigma_norm_scalar

    n, shape, dt = cfg.agents.n, cfg.shape, cfg.simulation.dt
    r = float(interaction_range(polygon_spacing(n, shape.d_L), shape.kappa))
    r_alpha = float(sigma_norm_scalar(r, shape.eps))
    tr = run_fused(cfg, seeds, t_end, int(round(0.5 / dt)))
    print(f"c2α = {cfg.gains.c2_alpha:g}, dt = {dt:g}, {len(seeds)} seeds")
    for k, t in enumerate(tr.t):
        lam = np.zeros(len(seeds))
        for b in range(len(seeds)):
            q = tr.q[k, b]
            pairs = cKDTree(q).query_pairs(r, output_type="ndarray")
            if len(pairs) == 0:
                continue
            w = rho_h(sigma_norm_scalar(np.linalg.norm(q[pairs[:, 0]] - q[pairs[:, 1]], axis=1), shape.eps) / r_alpha, shape.h)
            rows, cols = np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]]
            adjacency = coo_matrix((np.r_[w, w], (rows, cols)), shape=(n, n)).tocsr()
            laplacian = diags(np.asarray(adjacency.sum(axis=1)).ravel()) - adjacency
            lam[b] = eigsh(laplacian, k=1, which="LA", return_eigenvectors=False)[0]
        g = dt * cfg.gains.c2_alpha * lam
        print(f"t = {t:5.1f} s: dt c2α λ_max median {np.median(g):.2f}, largest {g.max():.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--combine", nargs="+", metavar="SEEDS.csv")
    ap.add_argument("--table-out")
    ap.add_argument("n", nargs="?", type=int)
    ap.add_argument("integrator", nargs="?")
    ap.add_argument("seeds", nargs="?")
    ap.add_argument("t_final", nargs="?", type=float)
    ap.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    ap.add_argument("--leader-speed", type=float, default=0.0)
    ap.add_argument("--record-every", type=int, default=10)
    ap.add_argument("--out")
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("--closest-windows", metavar="T1,T2,...")
    ap.add_argument("--close-passes", type=float, metavar="T_END")
    ap.add_argument("--arrival", type=float, metavar="T_END")
    ap.add_argument("--consensus-modes", type=float, metavar="T_END")
    args = ap.parse_args()
    if args.combine:
        combine(args.combine, args.table_out)
        return
    if args.t_final is None:
        ap.error("need N INTEGRATOR START:END T_FINAL (or --combine)")
    lo, hi = (int(v) for v in args.seeds.split(":"))
    overrides = {key: float(value) for key, value in (kv.split("=") for kv in args.overrides)}
    cfg = case_config("robust", args.n, args.integrator, args.leader_speed, args.t_final, record_every=args.record_every, overrides=overrides)
    seeds = list(range(lo, hi))
    if args.trace:
        trace(cfg, seeds)
        return
    if args.close_passes is not None:
        close_passes(cfg, seeds, args.close_passes)
        return
    if args.arrival is not None:
        arrival(cfg, seeds, args.arrival)
        return
    if args.consensus_modes is not None:
        consensus_modes(cfg, seeds, args.consensus_modes)
        return
    if args.closest_windows:
        closest_windows(cfg, seeds, [float(t) for t in args.closest_windows.split(",")])
        return
    started = time.time()
    tts, closest, nan = run_case(cfg, seeds)
    ok = np.isfinite(tts)
    print(
        f"N={args.n} {args.integrator} v={args.leader_speed:g} {overrides} settled {ok.sum()}/{len(tts)} tts {np.round(tts, 0).tolist()} "
        f"closest {np.nanmin(closest):.3f} nan {nan.sum()} [{time.time() - started:.0f}s]",
        flush=True,
    )
    if args.out:
        case = dict(mode="robust", n=args.n, integrator=args.integrator, leader_speed=args.leader_speed, t_final=args.t_final)
        if overrides or args.record_every != 5:
            case["variant"] = {"overrides": overrides, "record_every": args.record_every}
        write_seeds(args.out, case, seeds, tts, closest, nan)


if __name__ == "__main__":
    main()
