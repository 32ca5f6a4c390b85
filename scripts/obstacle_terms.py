"""The α, γ and β accelerations of eq. 4 acting on one agent at recorded times.

Usage: python scripts/obstacle_terms.py SCENARIO SEED AGENT TIMES [OVERRIDES_JSON]
e.g.   python scripts/obstacle_terms.py obstacles-stationary-leader 0 7 3.0,3.4,3.7 '{"simulation.dt": 0.02, "obstacles.d_prime_ratio": 1.0}'
Re-evaluates the terms on the recorded states (the default α backend), prints the
agent's position, velocity, clearance to each obstacle and the three terms.
"""

import json
import sys

import numpy as np

from flockform.terms.beta import BetaSettings, BetaTerm
from flockform.terms.control import AlphaTerm, GammaTerm, StepContext
from flockform.formation import Formation
from flockform.obstacles import ObstacleField
from flockform.scenario.runner import run_scenario


def main() -> None:
    name, seed, agent = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    times = [float(x) for x in sys.argv[4].split(",")]
    overrides = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
    res = run_scenario(name, seeds=[seed], overrides=overrides)
    traj, cfg = res.trajectory, res.config
    field = ObstacleField.from_config(cfg.obstacles)
    beta = BetaTerm(field, BetaSettings.from_config(cfg.obstacles, traj.spacing[0]))
    for t in times:
        k = int(np.argmin(np.abs(traj.t - t)))
        ctx = StepContext(
            q=traj.q[k], p=traj.p[k], sensed=traj.alive[k], active=traj.alive[k], t=float(traj.t[k]),
            q_r=traj.leader_q[k][None], p_r=traj.leader_p[k][None], params=traj.params,
            formation=Formation(traj.d_L[k], traj.n_agents[k]),
        )
        terms = {"alpha": AlphaTerm()(ctx), "gamma": GammaTerm()(ctx), "beta": beta(ctx)}
        clear = field.clearance(traj.q[k, 0, agent], float(traj.t[k]))
        parts = "  ".join(f"{n} {np.round(u[0, agent], 1)}" for n, u in terms.items())
        print(f"t {traj.t[k]:.2f}  q {np.round(traj.q[k, 0, agent], 2)}  p {np.round(traj.p[k, 0, agent], 2)}  clearance {np.round(clear, 2)}  {parts}")


if __name__ == "__main__":
    main()
