"""Extend the controller: add a control term and a supervisor without touching the engine.

A control term is any callable ``term(ctx) -> (B, N, D)`` accelerations; the
engine sums the terms. A supervisor is ``sup(t, state, formation) -> (state,
formation, events)`` and runs before every step. Here a constant "wind" pushes
the agents, and a supervisor grows the formation's radius from 5 to 7 at 30 s.

Run: python examples/custom_term.py
"""

from dataclasses import dataclass

import numpy as np

import flockform as ff
from flockform.metrics import formation as metrics


@dataclass(frozen=True)
class Wind:
    """A uniform acceleration on every agent, shape (D,)."""

    accel: np.ndarray

    def __call__(self, ctx: ff.StepContext) -> np.ndarray:
        return np.broadcast_to(self.accel, ctx.q.shape)


@dataclass(frozen=True)
class GrowAt:
    """Set d_L to ``radius`` at time ``t_switch`` (eq. 8 follows through the formation)."""

    t_switch: float
    radius: float

    def __call__(self, t, state, formation):
        if t < self.t_switch or np.all(formation.d_L == self.radius):
            return state, formation, []
        new = formation.with_changes(d_L=np.full_like(formation.d_L, self.radius))
        events = [{"time_s": t, "batch": b, "kind": "grow", "d_L": self.radius} for b in range(len(new.d_L))]
        return state, new, events


def main() -> None:
    params = ff.BatchParams.from_params(ff.ControllerParams(), batch=2)
    start = ff.State.random_normal(batch=2, n_agents=8, std=10.0, seed=3)
    terms = (*ff.default_terms(), Wind(np.array([0.3, 0.0])))
    traj = ff.simulate(
        start,
        params,
        ff.Stationary(),
        t_final=60.0,
        integrator="semi-implicit",
        terms=terms,
        supervisors=[GrowAt(30.0, 7.0)],
        record_every=10,
    )
    dist = metrics.leader_distances(traj.q[-1], traj.leader_q[-1])
    print("events:", [(e["time_s"], e["kind"]) for e in traj.events])
    print("final mean distance to the leader per run:", np.round(np.nanmean(dist, axis=1), 3))
    print("(the wind's steady push shifts the ring slightly off d_L = 7)")


if __name__ == "__main__":
    main()
