"""Time the output stages of ``flockform run polygon-failures`` against the simulation itself.

Run: ``python benchmarks/bench_outputs.py [--repeat 3]``. Prints the median wall
time of each stage and its ratio to the simulation measured in the same run
(the baseline): saving the run directory (NetCDF + JSON + TOML), the five
figures as PNG and PDF, and the MP4 and GIF animations.

``--agents N --record-agents K [--steps 100 --record-every 10]`` instead runs
``polygon-failures`` with N agents (no failures, d_L grown with N) and compares
saving the run directory with every agent against ``simulation.record_agents = K``
(the baseline is the save of every agent): median save time and the size of
``trajectory.nc``.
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


def _subset_study(args) -> None:
    """Save time and trajectory.nc size with every agent against ``simulation.record_agents = K``."""
    overrides = {"agents.n": args.agents, "failures.count": 0, "shape.d_L": max(5.0, 0.4 * args.agents),
                 "simulation.t_final": args.steps * 0.1, "simulation.record_every": args.record_every}
    result = run_scenario(args.scenario, overrides=overrides)
    cfg = result.config
    subset = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"record_agents": args.record_agents})})
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        write_run(Path(tmp) / "warm-up", subset, result.trajectory, result.seeds, result.metrics)  # imports xarray and h5netcdf
        for label, c in ((f"every agent ({args.agents})", cfg), (f"record_agents = {args.record_agents}", subset)):
            out = Path(tmp) / label.split()[0]
            t = _median_time(lambda: write_run(out, c, result.trajectory, result.seeds, result.metrics), args.repeat)
            rows[label] = (t, (out / "trajectory.nc").stat().st_size)
    base_t, base_size = next(iter(rows.values()))
    print(f"scenario {args.scenario}, N = {args.agents}, {args.steps} steps, {len(result.trajectory.t)} frames, median of {args.repeat}")
    for label, (t, size) in rows.items():
        print(f"{label:<28} save {t:7.3f} s ({t / base_t:5.3f} x)   trajectory.nc {size / 2**20:8.2f} MiB ({size / base_size:6.4f} x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", default="polygon-failures")
    parser.add_argument("--agents", type=int, help="compare saving every agent with --record-agents at this N")
    parser.add_argument("--record-agents", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--record-every", type=int, default=10)
    args = parser.parse_args()
    if args.agents:
        _subset_study(args)
        return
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
