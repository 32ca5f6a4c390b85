"""The first author's scripts (docs/authors.md): the ``authors-*`` scenarios, checked for what those scripts show.

Not claims of the paper's text: what the authors' own runs show (a still ring
under explicit Euler at dt = 0.1, no agent inside an obstacle, the ring
expanding and shrinking). Like every experiment, ``flockform reproduce`` runs
it under each ``model.law``.
"""

from __future__ import annotations

import numpy as np

from ..model import Budget, Claim, ExperimentResult, Reading, Table
from ..registry import experiment
from ..runs import run_for_report, run_record

DIST_TOL, SPEED_TOL = 1e-9, 1e-6

_READINGS = (
    Reading("The authors' law differs from the printed one in four places (α and leader sigmoid arguments, β velocity, "
            "failure timing); model.law switches all four, each is also a setting of its own.", "docs/authors.md#deviations"),
    Reading("The authors' start positions, leader speed and failure times are not in the paper: the scenarios use a fixed "
            "start drawn once, the paper scenarios' leader speed and five listed failures.", "docs/authors.md#scenarios"),
    Reading("authors-size-scaling runs the authors' size-scaling supervisor (scaling.supervisor = 'authors'): circles with "
            "R >= d_L expand the ring for 100 steps, the other obstacles shrink it for 50, each change one step after its "
            "decision.", "docs/authors.md#scaling-supervisor"),
)


def _settle(traj) -> tuple[np.ndarray, np.ndarray]:
    """Worst |‖q_i − q_r‖ − d_L| and worst ‖p_i − p_r‖ of the final frame's alive agents, each shape (B,)."""
    alive = traj.alive[-1]
    dist = np.linalg.norm(traj.q[-1] - traj.leader_q[-1], axis=-1)
    err = np.where(alive, np.abs(dist - traj.d_L[-1][:, None]), 0.0).max(axis=1)
    speed = np.where(alive, np.linalg.norm(traj.p[-1] - traj.leader_p_tracked[-1], axis=-1), 0.0).max(axis=1)
    return err, speed


@experiment("authors-scripts", "The first author's scripts", "authors' code", order=12,
            scenarios=("authors-polygon-failures", "authors-obstacles", "authors-size-scaling"))
def authors_scripts(budget: Budget) -> ExperimentResult:
    """The authors' polygon, obstacle and size-scaling runs: settling, clearance, scaling events."""
    poly = run_for_report("authors-polygon-failures", budget)
    err, speed = _settle(poly.trajectory)
    n_seeds = len(poly.seeds)
    settled = int(np.sum((err < DIST_TOL) & (speed < SPEED_TOL)))
    claims = [Claim(
        "Polygon with failures (authors' parameters, explicit Euler, dt = 0.1): the survivors end exactly on the ring and stand still.",
        "the authors' script: a still ring", f"settled in {settled}/{n_seeds} runs; worst distance error {err.max():.1e}, "
        f"worst relative speed {speed.max():.1e}", settled == n_seeds,
        f"every run: |‖q_i − q_r‖ − d_L| < {DIST_TOL:g} and ‖p_i − p_r‖ < {SPEED_TOL:g} for every survivor at the final time")]
    obst = run_for_report("authors-obstacles", budget)
    clear = np.array([m["min_obstacle_clearance"] for m in obst.metrics])
    claims.append(Claim("Obstacle avoidance (the authors' layout, d′ = 3): no agent enters an obstacle.", "no collision",
                        f"min clearance > 0 in {int(np.sum(clear > 0))}/{clear.size} runs; smallest {clear.min():.3f}",
                        bool(np.all(clear > 0)), "minimum signed clearance over the run > 0 in every run"))
    scal = run_for_report("authors-size-scaling", budget)
    kinds = [{e["kind"] for e in m["scaling_events"]} for m in scal.metrics]
    both = sum({"expand", "shrink"} <= k for k in kinds)
    sclear = np.array([m["min_obstacle_clearance"] for m in scal.metrics])
    claims.append(Claim("Size scaling (the authors' layout): the ring expands at the large obstacle and shrinks between the small ones, "
                        "without entering an obstacle.", "expand, then shrink; no collision",
                        f"expanded and shrank in {both}/{len(kinds)} runs; smallest clearance {sclear.min():.3f}",
                        both == len(kinds) and bool(np.all(sclear > 0)), "an expand and a shrink event and clearance > 0 in every run"))
    table = Table("Final state of authors-polygon-failures", ("seed", "survivors", "max |dist − d_L|", "max relative speed"),
                  tuple((str(s), str(int(poly.trajectory.alive[-1, b].sum())), f"{err[b]:.2e}", f"{speed[b]:.2e}")
                        for b, s in enumerate(poly.seeds)))
    records = {"polygon": run_record(poly), "obstacles": run_record(obst), "size_scaling": run_record(scal)}
    return ExperimentResult(claims=tuple(claims), tables=(table,), readings=_READINGS, records=records)
