"""The step-size limit of the obstacle scenarios, and the period-2 flip it predicts.

Usage: ``python scripts/step_stability.py [--simulate]``

1. For each built-in obstacle scenario: the spectral radius of one step of each
   integrator, linearised at the formed polygon (flockform.engine.stability), at
   dt = 0.1 and 0.05, the largest stable dt, and the limit of the agent–leader mode
   alone (``leader_dt_limit``, the general pre-run check).
2. With ``--simulate``: ``obstacles-moving-leader`` for seeds 0–7 at dt = 0.1
   and 0.05 (safety filter on, as shipped): the largest agent speed relative to
   the leader at the final frame, and the cosine between the relative velocities
   of the last two frames (−1: the velocity reverses every step).
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

from flockform.engine.stability import largest_stable_dt, leader_dt_limit, spectral_radius, step_matrix
from flockform.scenario.builtin import get_config
from flockform.scenario.features.obstacle_checks import polygon_jacobians
from flockform.scenario.runner import ScenarioWarning, run_scenario

SCENARIOS = ("obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling")


def linear_table() -> None:
    print(f"{'scenario':<30} {'integrator':<14} {'rho(dt=0.1)':>11} {'rho(dt=0.05)':>12} {'largest stable dt':>18} {'leader-mode limit':>18}")
    for name in SCENARIOS:
        jq, jp = polygon_jacobians(get_config(name))
        for integ in ("euler", "semi-implicit"):
            r1 = spectral_radius(step_matrix(jq, jp, 0.1, integ))
            r2 = spectral_radius(step_matrix(jq, jp, 0.05, integ))
            lead = leader_dt_limit(get_config(name, {"simulation.integrator": integ}))
            print(f"{name:<30} {integ:<14} {r1:>11.4f} {r2:>12.4f} {largest_stable_dt(jq, jp, integ):>18.4f} {lead:>18.4f}")


def flip() -> None:
    warnings.simplefilter("ignore", ScenarioWarning)
    for dt in (0.1, 0.05):
        res = run_scenario("obstacles-moving-leader", seeds=range(8), overrides={"simulation.dt": dt})
        tr = res.trajectory
        rel = tr.p[-2:] - tr.leader_p[-2:, None, None, :]  # (2, B, N, D)
        speed = np.linalg.norm(rel[-1], axis=-1).max(axis=-1)
        num = np.einsum("bnd,bnd->b", rel[-1], rel[-2])
        den = np.sqrt(np.einsum("bnd,bnd->b", rel[-1], rel[-1]) * np.einsum("bnd,bnd->b", rel[-2], rel[-2]))
        cos = num / np.maximum(den, 1e-300)
        print(f"dt = {dt}: final max relative speed per seed {np.round(speed, 3).tolist()}; cosine of the last two relative velocities {np.round(cos, 2).tolist()}")


if __name__ == "__main__":
    linear_table()
    if "--simulate" in sys.argv[1:]:
        flip()
