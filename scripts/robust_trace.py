"""Trace the closest pair of robust-law runs step by step (docs/robust.md, "The method, argued", item 6).

Runs one study case (:func:`flockform.formed_study.case_config`, stationary
leader, every step recorded) for the given seeds with the fused kernel and
prints, per seed, the closest pair after 5 s (× d), when it happens, the two
agents' distances to the leader and speeds around that step, and the closest
pair from later times on.

Usage: python scripts/robust_trace.py N INTEGRATOR SEED[,SEED...] T_FINAL [KEY=VALUE ...]

e.g. ``python scripts/robust_trace.py 100 euler 1000012,1000067 60 model.euler_lookahead=0``
(a 0/1 value is a switch).
"""

from __future__ import annotations

import sys

import numpy as np

from flockform.engine.fused import simulate_fused
from flockform.formation import Formation
from flockform.formed_study import case_config
from flockform.geometry import polygon_spacing
from flockform.params import BatchParams
from flockform.scenario.runner import build_leader, initial_state


def _value(key: str, text: str):
    return bool(int(text)) if key.startswith("model.") and text in ("0", "1") else float(text)


def main() -> None:
    n, integ = int(sys.argv[1]), sys.argv[2]
    seeds = [int(s) for s in sys.argv[3].split(",")]
    t_final = float(sys.argv[4])
    overrides = {key: _value(key, value) for key, value in (kv.split("=") for kv in sys.argv[5:])}
    cfg = case_config("robust", n, integ, 0.0, t_final, record_every=1, overrides=overrides)
    B = len(seeds)
    tr = simulate_fused(
        initial_state(cfg, seeds), BatchParams.from_params(cfg.controller_params, batch=B), build_leader(cfg.leader),
        t_final=t_final, dt=cfg.simulation.dt, integrator=integ, formation=Formation.uniform(B, cfg.shape.d_L, n),
        record_every=1, law=cfg.model.options,
    )
    d = float(polygon_spacing(n, cfg.shape.d_L))
    iu = np.triu_indices(n, 1)
    for b in range(B):
        q, p = tr.q[:, b], tr.p[:, b]
        dist = np.linalg.norm(q[:, :, None, :] - q[:, None, :, :], axis=-1)[:, iu[0], iu[1]]
        closest = dist.min(axis=1) / d
        r = np.linalg.norm(q - tr.leader_q[:, None, :], axis=-1)
        speed = np.linalg.norm(p, axis=-1)
        k = int(np.argmin(np.where(tr.t >= 5.0 - 1e-9, closest, np.inf)))
        print(f"seed {seeds[b]}: closest pair after 5 s {closest[k]:.3f} d at t = {tr.t[k]:.1f} s")
        for j in range(max(0, k - 3), min(len(tr.t), k + 3)):
            pair = int(dist[j].argmin())
            i1, i2 = iu[0][pair], iu[1][pair]
            print(f"  t={tr.t[j]:.1f} closest {closest[j]:.3f} d, agents {i1},{i2}: r = {r[j, i1]:.2f}, {r[j, i2]:.2f} m, speeds {speed[j, i1]:.2f}, {speed[j, i2]:.2f} m/s")
        for t_from in (5.0, 10.0, 20.0, 40.0):
            if t_from < t_final:
                j = int(np.searchsorted(tr.t, t_from - 1e-9))
                print(f"  closest from {t_from:g} s on: {closest[j:].min():.3f} d")


if __name__ == "__main__":
    main()
