"""A seed study: one algorithm on one scenario for several optimiser seeds, as independent tasks."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..version import __version__
from .run import RunSpec, atomic_write, atomic_write_csv, make_spec
from .table1 import plot_convergence
from ..errors import InputError

__all__ = ["seed_specs", "write_seed_study"]


def seed_specs(algorithm: str, scenario: str | Path, *, seed: int = 0, n_seeds: int = 2, population: int | None = None, iterations: int | None = None, overrides: dict[str, Any] | None = None, kernel: str = "auto") -> list[RunSpec]:
    """Specifications for optimiser seeds ``seed, seed + 1, …, seed + n_seeds − 1``.

    Parameters
    ----------
    algorithm : str
    scenario : str | Path
    seed : int, optional
    n_seeds : int, optional
    population : int, optional
    iterations : int, optional
    overrides : dict[str, Any], optional
    kernel : str, optional
    """
    if n_seeds < 1:
        raise InputError(f"--seeds must be >= 1; got {n_seeds}")
    specs = []
    for s in range(seed, seed + n_seeds):
        spec = make_spec(algorithm, scenario, seed=s, population=population, iterations=iterations, overrides=overrides, kernel=kernel)
        specs.append(RunSpec(spec.algorithm, spec.config, spec.seed, spec.kernel, f"seed{s}"))
    return specs


def write_seed_study(results: Sequence[dict], out_root: str | Path, command: str = "") -> dict[str, Path]:
    """Write ``seeds.md``, ``seeds.csv`` (one row per seed, then the median) and ``convergence.png``.

    Parameters
    ----------
    results : Sequence[dict]
    out_root : str | Path
    command : str, optional
    """
    root = Path(out_root)
    keys = ("seed", "best_fitness", "iterations_done", "elapsed_s")
    rows = [{k: r[k] for k in keys} | {"compile_s": r.get("compile_s"), "heldout_success_rate": r["heldout"]["success_rate"]} for r in results]
    atomic_write_csv(root / "seeds.csv", rows)
    first = results[0]
    costs = np.array([r["best_fitness"] for r in results])
    lines = [
        f"# Seed study: {first['algorithm'].upper()} on {first['scenario']}",
        "",
        f"Fitness: {first['fitness_rule']}; population {first['population']}, {first['iterations']} iterations; flockform {__version__}."
        + (f" Command: `{command}`." if command else ""),
        "",
        "| Seed | Cost | Held-out success | Iterations done |",
        "|---|---|---|---|",
        *(f"| {r['seed']} | {r['best_fitness']:.4g} | {r['heldout_success_rate']} | {r['iterations_done']} |" for r in rows),
        "",
        f"Median cost {np.median(costs):.4g}, min {costs.min():.4g}, max {costs.max():.4g} over {len(costs)} seeds.",
        "",
    ]
    atomic_write(root / "seeds.md", "\n".join(lines).encode())
    figure = root / "convergence.png"
    plot_convergence(results, figure, label=lambda r: f"seed {r['seed']}")
    return {"markdown": root / "seeds.md", "csv": root / "seeds.csv", "figure": figure}
