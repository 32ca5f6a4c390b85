"""N = 1000 under the robust law on a few seeds: settled count and each seed's time to settle (docs/robust.md, "Leads").

One case of ``flockform study formed`` (:func:`flockform.formed_study.case_config`,
:func:`flockform.formed_study.run_case`: the fused cell-list kernel from
N = 192 on), with frames every 1 s instead of 0.5 s to hold 1000 agents × 300 s
in memory, and optional dotted overrides of the robust bundle.

Usage: python scripts/robust_n1000.py N INTEGRATOR START:END T_FINAL [KEY=VALUE ...] [--trace]

``--trace`` prints, every 25 s, each seed's largest angular gap (× d), largest
relative radius error and fastest speed relative to the leader.

e.g. ``python scripts/robust_n1000.py 1000 semi-implicit 1000000:1000016 300 model.c2_gamma_tangential=0.05``
"""

from __future__ import annotations

import sys
import time

import numpy as np

from flockform.formed_study import case_config, run_case
from flockform.geometry import polygon_spacing
from flockform.metrics.formation import adjacent_distances, leader_distances, relative_speed_max


def trace(cfg, seeds) -> None:
    """Print the largest gap, radius error and relative speed of each seed every 25 s."""
    from flockform.engine.fused import simulate_fused
    from flockform.formation import Formation
    from flockform.params import BatchParams
    from flockform.scenario.runner import build_leader, initial_state

    n, sim = cfg.agents.n, cfg.simulation
    every = int(round(25.0 / sim.dt))
    B = len(seeds)
    tr = simulate_fused(
        initial_state(cfg, seeds), BatchParams.from_params(cfg.controller_params, batch=B), build_leader(cfg.leader),
        t_final=sim.t_final, dt=sim.dt, integrator=sim.integrator, formation=Formation.uniform(B, cfg.shape.d_L, n),
        record_every=every, law=cfg.model.options,
    )
    d = float(polygon_spacing(n, cfg.shape.d_L))
    q_r = np.broadcast_to(tr.leader_q[:, None, :], tr.q.shape[:2] + (tr.q.shape[-1],))
    radius = leader_distances(tr.q, q_r, tr.alive)
    gaps = adjacent_distances(tr.q, tr.alive, "angular", q_r)
    speed = relative_speed_max(tr)
    for b, seed in enumerate(seeds):
        print(f"seed {seed}")
        for j, t in enumerate(tr.t):
            err = np.abs(radius[j, b] - cfg.shape.d_L).max() / cfg.shape.d_L
            print(f"  t={t:5.0f} s  largest gap {np.nanmax(gaps[j, b]) / d:7.2f} d  radius error {100 * err:.4f} %  fastest {speed[j, b]:.4f} m/s")


def main() -> None:
    n, integ = int(sys.argv[1]), sys.argv[2]
    lo, hi = (int(v) for v in sys.argv[3].split(":"))
    t_final = float(sys.argv[4])
    rest = [a for a in sys.argv[5:] if a != "--trace"]
    overrides = {key: float(value) for key, value in (kv.split("=") for kv in rest)}
    cfg = case_config("robust", n, integ, 0.0, t_final, record_every=10, overrides=overrides)
    if "--trace" in sys.argv[5:]:
        trace(cfg, list(range(lo, hi)))
        return
    started = time.time()
    tts, closest, nan = run_case(cfg, list(range(lo, hi)))
    ok = np.isfinite(tts)
    print(
        f"N={n} {integ} {overrides} settled {ok.sum()}/{len(tts)} tts {np.round(tts, 0).tolist()} "
        f"closest {np.nanmin(closest):.3f} nan {nan.sum()} [{time.time() - started:.0f}s]",
        flush=True,
    )


if __name__ == "__main__":
    main()
