"""Measured outcomes of the obstacle scenarios quoted in docs/obstacles.md.

Usage: python scripts/obstacle_outcomes.py SCENARIO SEEDS [OVERRIDES_JSON]
e.g.   python scripts/obstacle_outcomes.py obstacles-moving-leader 0-15 '{"leader.velocity": [0.3, 0.0]}'
Prints one line per seed: min obstacle clearance (negative = collision), the
obstacle where it occurred, min inter-agent distance, and the scaling events.
"""

import json
import sys

from flockform.scenario.runner import run_scenario


def main() -> None:
    name, seeds = sys.argv[1], sys.argv[2]
    lo, _, hi = seeds.partition("-")
    seed_list = list(range(int(lo), int(hi or lo) + 1))
    overrides = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    res = run_scenario(name, seeds=seed_list, overrides=overrides)
    collisions = 0
    for m in res.metrics:
        worst = min(m["min_clearance_per_obstacle"], key=m["min_clearance_per_obstacle"].get)
        events = " ".join(f"{e['kind']}@{e['time_s']:.1f}s->{e['d_L']:g}" for e in m["scaling_events"])
        collisions += m["min_obstacle_clearance"] < 0
        after = m["min_inter_agent_distance_after_forming"]
        after = "never formed" if after is None else f"{after:.3f}"
        print(f"seed {m['seed']:2d}  min_clearance {m['min_obstacle_clearance']:7.3f} ({worst})  min_inter_agent {m['min_inter_agent_distance']:.3f} (after forming: {after})  formed at end: {m['formed']}  events: {events or '-'}")
    print(f"{collisions} of {len(seed_list)} seeds enter an obstacle")


if __name__ == "__main__":
    main()
