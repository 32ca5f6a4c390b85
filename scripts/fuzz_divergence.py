"""Fuzz 10⁴ valid configurations: does any run give NaN without being reported as diverged?

Each configuration draws the four gains of eq. 4 log-uniformly in [0.05, 200],
dt uniformly in [0.01, 0.5] s, N in 3..12, init_std in [1, 30] m and the
integrator. Configurations are simulated in batches (one dt, N, integrator per
batch of ``--batch`` members) by :func:`flockform.engine.simulate` (dense
backend) and, as an independent reference, by a plain loop of the same terms
*without* the divergence guard. A configuration counts as

* ``nan_unreported`` when the guarded run has a non-finite state or metric
  while its status is ``ok``, or the unguarded reference went non-finite while
  the guarded run did not report ``diverged`` (the target is 0);
* ``diverged`` when the guarded run reports it; the stability warning
  (:func:`flockform.engine.stability.stability_warning`) is compared with it.

    PYTHONPATH=src python scripts/fuzz_divergence.py --configs 10000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from flockform.scenario.config import ScenarioConfig
from flockform.terms.control import AlphaTerm, GammaTerm, StepContext
from flockform.engine import simulate
from flockform.formation import Formation
from flockform.leader import Stationary
from flockform.metrics.formation import summarize
from flockform.params import BatchParams, ControllerParams, Gains
from flockform.engine.stability import leader_dt_limit


def unguarded_blows_up(q0, params, dt, n_steps, integrator) -> np.ndarray:
    """Plain eq. 3 loop without the guard; True where the state became non-finite. Shape (B,)."""
    B, N, D = q0.shape
    q, p = q0.copy(), np.zeros_like(q0)
    alive = np.ones((B, N), bool)
    formation = Formation(d_L=params.d_L.copy(), n_agents=np.full(B, N))
    terms = (AlphaTerm(), GammaTerm())
    zero = np.zeros((B, D))
    bad = np.zeros(B, bool)
    with np.errstate(all="ignore"):
        for k in range(n_steps):
            ctx = StepContext(q=q, p=p, sensed=alive, active=alive, t=k * dt, q_r=zero, p_r=zero, params=params, formation=formation)
            u = terms[0](ctx) + terms[1](ctx)
            if integrator == "euler":
                q, p = q + dt * p, p + dt * u
            else:
                p = p + dt * u
                q = q + dt * p
            bad |= ~(np.isfinite(q).all(axis=(1, 2)) & np.isfinite(p).all(axis=(1, 2)))
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=10_000)
    ap.add_argument("--batch", type=int, default=250)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    counts = {"configs": 0, "diverged": 0, "nan_unreported": 0, "reference_nan": 0, "warned": 0, "warned_and_diverged": 0, "diverged_unwarned": 0}
    start = time.perf_counter()
    while counts["configs"] < args.configs:
        B = min(args.batch, args.configs - counts["configs"])
        dt = float(rng.uniform(0.01, 0.5))
        n = int(rng.integers(3, 13))
        integrator = str(rng.choice(["euler", "semi-implicit"]))
        t_final = min(40.0, 400 * dt)
        gains = np.exp(rng.uniform(np.log(0.05), np.log(200.0), size=(B, 4)))
        cands = [ControllerParams(gains=Gains(c1_alpha=g[0], c2_alpha=g[1], c1_gamma=g[2], c2_gamma=g[3])) for g in gains]
        params = BatchParams.from_params(cands)
        q0 = rng.normal(size=(B, n, 2)) * rng.uniform(1.0, 30.0, size=(B, 1, 1))
        from flockform.state import State

        traj = simulate(State.at_rest(q0), params, Stationary(np.zeros(2)), t_final=t_final, dt=dt, integrator=integrator, record_every=10)
        metrics = [m.to_dict() for m in summarize(traj)]
        ref_bad = unguarded_blows_up(q0, params, dt, int(round(t_final / dt)), integrator)
        finite_state = np.isfinite(traj.q).all(axis=(0, 2, 3)) & np.isfinite(traj.p).all(axis=(0, 2, 3))
        for b, m in enumerate(metrics):
            diverged = m["status"] == "diverged"
            numbers_ok = all(math.isfinite(v) for v in m.values() if isinstance(v, float))
            if (not diverged and not (finite_state[b] and numbers_ok)) or (ref_bad[b] and not diverged):
                counts["nan_unreported"] += 1
            cfg = ScenarioConfig.model_validate({"gains": cands[b].gains.model_dump(), "simulation": {"dt": dt, "t_final": t_final, "integrator": integrator}, "agents": {"n": n}})
            warned = dt >= leader_dt_limit(cfg)
            counts["diverged"] += diverged
            counts["reference_nan"] += bool(ref_bad[b])
            counts["warned"] += warned
            counts["warned_and_diverged"] += warned and diverged
            counts["diverged_unwarned"] += diverged and not warned
        counts["configs"] += B
    counts["seconds"] = round(time.perf_counter() - start, 1)
    print(json.dumps(counts, indent=2))


if __name__ == "__main__":
    main()
