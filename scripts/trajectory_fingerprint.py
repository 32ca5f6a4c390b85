"""SHA-256 of every step's positions and velocities of the shipped scenarios that run the safety filter.

Usage::

    python scripts/trajectory_fingerprint.py [--seeds A-B] [SCENARIO ...]

Runs each scenario (default: every built-in scenario whose file sets
``obstacles.safety = "cbf"``) for the seeds (default 0-15) as one batch,
recording every step, and prints one line per scenario with the number of
recorded steps and the hash of the recorded ``q`` and ``p`` arrays. Two
checkouts that print the same lines produce bit-identical trajectories: run it
with ``PYTHONPATH`` pointing at each checkout's ``src``.
"""

from __future__ import annotations

import argparse
import hashlib
import warnings

from flockform.scenario.builtin import get_config, scenario_data, scenario_names
from flockform.scenario.runner import ScenarioWarning, prepare_scenario


def filtered_scenarios() -> list[str]:
    """Built-in scenarios whose file turns the safety filter on."""
    return [n for n in scenario_names() if scenario_data(n).get("obstacles", {}).get("safety") == "cbf"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*")
    ap.add_argument("--seeds", default="0-15", help="A-B, both included")
    args = ap.parse_args(argv)
    lo, hi = (int(x) for x in args.seeds.split("-"))
    warnings.simplefilter("ignore", ScenarioWarning)
    for name in args.scenarios or filtered_scenarios():
        traj = prepare_scenario(get_config(name, {}), list(range(lo, hi + 1))).simulate(record_every=1)
        digest = hashlib.sha256(traj.q.tobytes() + traj.p.tobytes()).hexdigest()
        print(f"{name} seeds {args.seeds}: {traj.q.shape[0]} steps, sha256(q, p) {digest}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
