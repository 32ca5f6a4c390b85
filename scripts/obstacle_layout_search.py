"""Random layouts for obstacles-stationary-leader, to see whether any keeps the agents out.

Usage: python scripts/obstacle_layout_search.py RNG_SEED N_LAYOUTS [OVERRIDES_JSON]
Draws N_LAYOUTS layouts (one obstacle of radius 3 and three of radius 1.5 between
x = 16 and 30, |y| <= 8, at least 15 from the origin minus radius, 9 from the
leader at (40, 0) and 1 from each other), runs seeds 0-7 for each and prints how
many seeds enter an obstacle, then the best layout found.
"""

import json
import sys

import numpy as np

from flockform.scenario.runner import run_scenario

LEADER = np.array([40.0, 0.0])


def _valid(circles: list[tuple[np.ndarray, float]]) -> bool:
    for i, (c, r) in enumerate(circles):
        if np.linalg.norm(c - LEADER) - r < 9 or np.linalg.norm(c) - r < 15:
            return False
        if any(np.linalg.norm(c - c2) - r - r2 < 1.0 for c2, r2 in circles[:i]):
            return False
    return True


def main() -> None:
    rng = np.random.default_rng(int(sys.argv[1]))
    extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    best = None
    for _ in range(int(sys.argv[2])):
        while True:
            circles = [(np.array([rng.uniform(16, 28), rng.uniform(-8, 8)]), 3.0)]
            circles += [(np.array([rng.uniform(16, 30), rng.uniform(-8, 8)]), 1.5) for _ in range(3)]
            if _valid(circles):
                break
        table = [{"center": [round(float(c[0]), 1), round(float(c[1]), 1)], "radius": r} for c, r in circles]
        res = run_scenario("obstacles-stationary-leader", seeds=range(8), overrides={"leader.origin": LEADER.tolist(), "obstacles.circles": table, **extra})
        hits = sum(m["min_obstacle_clearance"] < 0 for m in res.metrics)
        print(f"{hits} of 8 seeds enter an obstacle: {json.dumps(table)}", flush=True)
        if best is None or hits < best[0]:
            best = (hits, table)
    print(f"best: {best[0]} of 8 seeds enter an obstacle: {json.dumps(best[1])}")


if __name__ == "__main__":
    main()
