"""The twelve runs of Table 1 (3 optimisers × 4 scenarios) and the table beside the paper's.

The runs are independent tasks (:mod:`flockform.optimize.tasks`); this module
builds their specifications and writes ``table1.md``, ``table1.csv`` and
``convergence.png`` from their results.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Sequence

from ..version import __version__
from ..io.atomic import atomic_path
from .run import RunSpec, atomic_write, atomic_write_csv, make_spec

__all__ = ["PAPER_TABLE1", "SCENARIOS", "table1_specs", "compile_per_worker", "compile_lines", "write_table1", "plot_convergence"]

#: Table 1 of the paper: (algorithm, scenario) -> (number of parameters as printed, cost).
PAPER_TABLE1: dict[tuple[str, int], tuple[int, float]] = {
    ("gwo", 1): (11, 2.4241),
    ("gwo", 2): (8, 9.1389),
    ("gwo", 3): (7, 6.3343),
    ("gwo", 4): (4, 1.61788),
    ("pso", 1): (11, 20.5801),
    ("pso", 2): (8, 10.1402),
    ("pso", 3): (7, 3.83659),
    ("pso", 4): (4, 4.86521),
    ("ga", 1): (11, 34.8627),
    ("ga", 2): (8, 33.7109),
    ("ga", 3): (7, 26.4257),
    ("ga", 4): (4, 25.6392),
}

#: Table 1's scenario numbers and the built-in scenarios that implement them (reading 10, docs/readings.md).
SCENARIOS: dict[int, str] = {1: "optimize-1", 2: "optimize-2", 3: "optimize-3", 4: "optimize-4"}

_ORDER = ("gwo", "pso", "ga")  # the paper's row order


def table1_specs(*, seed: int = 0, population: int | None = None, iterations: int | None = None, overrides: dict[str, Any] | None = None, kernel: str = "auto") -> list[RunSpec]:
    """The twelve run specifications, in the paper's row order (GWO, PSO, GA × scenarios 1–4).

    Parameters
    ----------
    seed : int, optional
    population : int, optional
    iterations : int, optional
    overrides : dict[str, Any], optional
    kernel : str, optional
    """
    return [
        make_spec(alg, SCENARIOS[sc], seed=seed, population=population, iterations=iterations, overrides=overrides, kernel=kernel, label=f"{alg}-s{sc}")
        for alg in _ORDER
        for sc in SCENARIOS
    ]


def _rows(results: Sequence[dict]) -> list[dict]:
    rows = []
    for r in results:
        sc = int(r["scenario"].rsplit("-", 1)[-1]) if r["scenario"] in SCENARIOS.values() else r["scenario"]
        n_paper, cost_paper = PAPER_TABLE1.get((r["algorithm"], sc), (None, None))
        rows.append(
            {
                "algorithm": r["algorithm"].upper(),
                "scenario": sc,
                "n_parameters_paper": n_paper,
                "n_parameters": r["n_parameters"],
                "cost_paper": cost_paper,
                "cost": r["best_fitness"],
                "heldout_success_rate": r["heldout"]["success_rate"],
                "heldout_fitness_median": r["heldout"]["fitness_median"],
                "population": r["population"],
                "iterations_done": r["iterations_done"],
                "seed": r["seed"],
                "elapsed_s": r["elapsed_s"],
                "compile_s": r.get("compile_s"),
                "worker": r.get("worker"),
                "kernel": r["kernel"],
            }
        )
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _seconds(v: float | None) -> str:
    return "–" if v is None else f"{v:.1f}"


def compile_per_worker(rows: Sequence[dict]) -> dict[str, float]:
    """Total warm-up (compile) seconds of each worker process, in the order the workers first appear.

    Parameters
    ----------
    rows : sequence of dict
        Rows with ``worker`` and ``compile_s`` (None for results written before
        they were recorded; such rows are skipped).

    Returns
    -------
    dict of str to float
        ``host:pid`` → sum of ``compile_s`` of that worker's runs.
    """
    out: dict[str, float] = {}
    for r in rows:
        if r.get("worker") is not None and r.get("compile_s") is not None:
            out[r["worker"]] = out.get(r["worker"], 0.0) + float(r["compile_s"])
    return out


def compile_lines(rows: Sequence[dict]) -> list[str]:
    """The Markdown lines under the table: compile seconds per worker and their sum (none if not recorded).

    Parameters
    ----------
    rows : sequence of dict
        Rows as for :func:`compile_per_worker`.

    Returns
    -------
    list of str
        ``["Compile per worker: host:pid S s, …; total S s.", ""]``, or ``[]``.
    """
    per_worker = compile_per_worker(rows)
    if not per_worker:
        return []
    items = ", ".join(f"{w} {s:.1f} s" for w, s in per_worker.items())
    return [f"Compile per worker: {items}; total {sum(per_worker.values()):.1f} s.", ""]


def write_table1(results: Sequence[dict], out_root: str | Path, command: str = "") -> dict[str, Path]:
    """Write ``table1.md``, ``table1.csv`` and ``convergence.png`` beside the paper's Table 1.

    Parameters
    ----------
    results : Sequence[dict]
    out_root : str | Path
    command : str, optional

    Returns
    -------
    dict of str to Path
        ``markdown``, ``csv`` and ``figure``.
    """
    root = Path(out_root)
    rows = _rows(results)
    atomic_write_csv(root / "table1.csv", rows)

    first = results[0]
    lines = [
        "# Table 1: comparison of optimisation algorithms",
        "",
        f"Fitness: {first['fitness_rule']}; integrator {first['integrator']}; population {first['population']}, "
        f"{first['iterations']} iterations planned; optimiser seed {first['seed']}; tuning start seed(s) {first['tuning_seeds']}; "
        f"flockform {__version__}." + (f" Command: `{command}`." if command else ""),
        "",
        "| Algorithm | Scenario | # params (paper) | # params | Cost (paper) | Cost | Held-out success | Iterations done | Time (s) | Compile (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['algorithm']} | {r['scenario']} | {_fmt(r['n_parameters_paper'])} | {r['n_parameters']} | {_fmt(r['cost_paper'])} | "
            f"{_fmt(r['cost'])} | {_fmt(r['heldout_success_rate'])} | {r['iterations_done']} | {r['elapsed_s']:.1f} | {_seconds(r['compile_s'])} |"
        )
    lines += [
        "",
        "*Time*: the optimiser's generations only. *Compile*: the kernel warm-up before them (numba's JIT compile, "
        "or loading it from the on-disk cache), paid once per worker process, so it is large only on each worker's first run.",
        "",
        *compile_lines(rows),
        "Scenarios 2 and 3: the paper's parameter counts (8, 7) are swapped against its text (7, 8); reading 10, docs/readings.md.",
        "",
    ]
    atomic_write(root / "table1.md", "\n".join(lines).encode())
    figure = root / "convergence.png"
    plot_convergence(results, figure)
    return {"markdown": root / "table1.md", "csv": root / "table1.csv", "figure": figure}


def plot_convergence(results: Sequence[dict], path: Path, label: Callable[[dict], str] = lambda r: r["algorithm"].upper()) -> None:
    """Best cost per iteration of every result, one panel per scenario, one line per ``label(result)``.

    Parameters
    ----------
    results : Sequence[dict]
    path : Path
    label : Callable[[dict], str], optional
    """
    from matplotlib.figure import Figure  # no pyplot: the caller's backend is left alone

    scenarios = sorted({r["scenario"] for r in results})
    fig = Figure(figsize=(3.2 * len(scenarios), 3.0))
    axes = fig.subplots(1, len(scenarios), squeeze=False, sharey=True)
    for ax, sc in zip(axes[0], scenarios):
        for r in results:
            if r["scenario"] == sc:
                ax.semilogy(range(1, len(r["history"]) + 1), r["history"], label=label(r))
        ax.set_title(sc)
        ax.set_xlabel("iteration")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("best cost (eq. 15)")
    axes[0][0].legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
