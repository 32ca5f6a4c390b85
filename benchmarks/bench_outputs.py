"""Time the output stages of ``flockform run polygon-failures`` against the simulation itself.

Run: ``python benchmarks/bench_outputs.py [--repeat 3]``. Prints the median wall
time of each stage and its ratio to the simulation measured in the same run
(the baseline): saving the run directory (NetCDF + JSON + TOML), the five
figures as PNG and PDF, and the MP4 and GIF animations.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from flockform import run_scenario
from flockform.animation import write_animation
from flockform.io import write_run
from flockform.plots import write_figures


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", default="polygon-failures")
    args = parser.parse_args()
    result = run_scenario(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        stages = {
            "simulation (baseline)": lambda: run_scenario(args.scenario),
            "run directory (nc+json+toml)": lambda: write_run(out / "run", result.config, result.trajectory, result.seeds, result.metrics),
            "5 figures (png+pdf)": lambda: write_figures(out / "figures", result.trajectory, result.config, result.seeds),
            "animation mp4": lambda: write_animation(out / "a.mp4", result.trajectory, result.config),
            "animation gif": lambda: write_animation(out / "a.gif", result.trajectory, result.config),
        }
        timings = {name: _median_time(fn, args.repeat) for name, fn in stages.items()}
    base = timings["simulation (baseline)"]
    print(f"scenario {args.scenario}: {len(result.trajectory.t)} frames, median of {args.repeat}")
    for name, t in timings.items():
        print(f"{name:<30} {t:8.2f} s   {t / base:6.2f} x simulation")


if __name__ == "__main__":
    main()
