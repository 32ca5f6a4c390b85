"""Step time of the obstacle scenarios with and without the safety filter (``obstacles.safety``).

Run: ``python benchmarks/bench_safety.py [B]`` (B seeds per batch, default 50).

For each shipped obstacle scenario, the whole run (the first B seeds from
1_000_000 on whose start lies outside every obstacle, every
step, recording every 10th; building the run and the metrics are not timed) is simulated with ``obstacles.safety = "off"`` and
``"cbf"``, alternating, twice each; the figure is the best wall and the
best process CPU time per step. The ratio cbf/off is measured in the same
process on the same machine, so it is robust to the machine's speed; the
process CPU time (all threads summed) is robust to other processes sharing
the cores.
"""

from __future__ import annotations

import platform
import sys
import time
import warnings

import numpy as np

from flockform import __version__
from flockform.obstacles import ObstacleField
from flockform.scenario.runner import ScenarioWarning, initial_state, prepare_scenario
from flockform.scenario.builtin import resolve_config

SCENARIOS = ("obstacles-moving-leader", "obstacles-stationary-leader", "size-scaling")
REPEATS = 2


def timed(name: str, seeds: list[int], safety: str) -> tuple[float, float, int]:
    """(wall s, CPU s, steps) of simulating ``name`` with ``obstacles.safety = safety`` (building and metrics excluded)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        prepared = prepare_scenario(resolve_config(name, {"obstacles.safety": safety}), seeds)
    w0, c0 = time.perf_counter(), time.process_time()
    prepared.simulate(record_every=10)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    sim = prepared.config.simulation
    return wall, cpu, int(round(sim.t_final / sim.dt))


def outside_seeds(name: str, B: int) -> list[int]:
    """The first B seeds from 1_000_000 on whose random start lies outside every obstacle (others are refused)."""
    cfg = resolve_config(name)
    field = ObstacleField.from_config(cfg.obstacles)
    pool = list(range(1_000_000, 1_000_000 + 2 * B + 10))
    clear = field.clearance(initial_state(cfg, pool).q, 0.0).min(axis=(1, 2))
    return [s for s, c in zip(pool, clear) if c > 0][:B]


def main(argv: list[str]) -> int:
    B = int(argv[1]) if len(argv) > 1 else 50
    print(f"flockform {__version__}, numpy {np.__version__}, {platform.processor() or platform.machine()}, B = {B}")
    print(f"{'scenario':<30} {'off ms/step':>12} {'cbf ms/step':>12} {'ratio (wall)':>13} {'ratio (CPU)':>12}")
    for name in SCENARIOS:
        seeds = outside_seeds(name, B)
        best = {"off": [np.inf, np.inf], "cbf": [np.inf, np.inf]}
        for _ in range(REPEATS):
            for safety in ("off", "cbf"):
                wall, cpu, steps = timed(name, seeds, safety)
                best[safety][0] = min(best[safety][0], wall / steps)
                best[safety][1] = min(best[safety][1], cpu / steps)
        off, cbf = best["off"], best["cbf"]
        print(f"{name:<30} {1e3 * off[0]:>12.3f} {1e3 * cbf[0]:>12.3f} {cbf[0] / off[0]:>13.3f} {cbf[1] / off[1]:>12.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
