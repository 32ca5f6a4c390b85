"""Table 1: the gains optimised by GWO, PSO and GA in the four scenarios (Sec. II-F, III-A).

Needs the optimiser (``flockform.optimize.table1``, ``flockform.optimize.tasks`` and the built-in ``optimize-1`` …
``optimize-4`` scenarios); listed as not available without it. The budget's
``optimiser_iterations`` replaces the paper's 500 iterations (``--quick``: 20).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from ..model import Budget, Claim, ExperimentResult, Reading, Table
from ..panels import new_figure, render
from ..registry import experiment

_READINGS = (
    Reading("Eq. 15 is evaluated at the final time only, with the N shortest pairwise distances as the adjacent ones: the "
            "paper's costs (1.6–35) are far too small for a sum over every step.", "docs/report.md#fitness"),
    Reading("Scenario 4 optimises c1α, c2α, c1γ, c2γ with the others fixed at the values of scenarios 2 and 3; the table's "
            "parameter counts for scenarios 2 and 3 (8, 7) are swapped against the text (7, 8).", "docs/report.md#table-1-scenarios"),
)


def _convergence(results: list[dict]):
    scenarios = sorted({r["scenario"] for r in results})
    fig = new_figure(12.0, 3.2)
    axes = np.atleast_1d(fig.subplots(1, len(scenarios), sharey=True))
    for ax, sc in zip(axes, scenarios):
        for r in results:
            if r["scenario"] == sc and r.get("history"):
                ax.semilogy(np.arange(1, len(r["history"]) + 1), r["history"], label=r["algorithm"].upper())
        ax.set_title(sc, fontsize=9)
        ax.set_xlabel("iteration")
    axes[0].set_ylabel("best cost, eq. 15")
    axes[0].legend(fontsize=7)
    return render(fig, "table1-convergence", "Table 1 runs: best eq. 15 cost per iteration, per scenario and algorithm.")


@experiment("table-1", "Optimisation of the flocking parameters", "Table 1",
            scenarios=("optimize-1", "optimize-2", "optimize-3", "optimize-4"), modules=("flockform.optimize.table1", "flockform.optimize.tasks"), order=5)
def table_1(budget: Budget) -> ExperimentResult:
    """The twelve optimiser runs (GWO, PSO, GA × scenarios 1–4), optimiser seed 0, beside the paper's Table 1."""
    from ...optimize.table1 import PAPER_TABLE1, table1_specs
    from ...optimize.tasks import run_tasks
    from ...scenario.builtin import get_config

    overrides = {} if budget.law is None else {"model.law": budget.law}
    if budget.time_scale < 1.0:
        overrides["simulation.t_final"] = get_config("optimize-1").simulation.t_final * budget.time_scale
    overrides = overrides or None
    specs = table1_specs(seed=0, iterations=budget.optimiser_iterations, population=budget.optimiser_population,
                         overrides=overrides, kernel=budget.optimiser_kernel)
    with tempfile.TemporaryDirectory(prefix="ff-table1-") as tmp:
        results = run_tasks(specs, tmp, jobs=max(1, min(budget.jobs, os.cpu_count() or 1)))
    rows, costs = [], {}
    for r in results:
        sc = int(str(r["scenario"]).rsplit("-", 1)[-1])
        n_paper, cost_paper = PAPER_TABLE1[(r["algorithm"], sc)]
        costs[(r["algorithm"], sc)] = r["best_fitness"]
        held_out = r.get("heldout", {}).get("success_rate")
        rows.append((r["algorithm"].upper(), str(sc), str(n_paper), str(r["n_parameters"]), f"{cost_paper:g}", f"{r['best_fitness']:.4g}",
                     "—" if held_out is None else f"{held_out:.2f}", str(r["iterations_done"])))
    best = min(costs, key=costs.get)
    table = Table("Table 1: cost of the best parameters, paper vs ours",
                  ("Algorithm", "Scenario", "# params (paper)", "# params", "Cost (paper)", "Cost", "Held-out success", "Iterations"),
                  tuple(rows), note=f"Optimiser seed 0, population {results[0]['population']}, {budget.optimiser_iterations} iterations, "
                  f"T = {specs[0].scenario.simulation.t_final:g} s (the paper: 30 × 500, T = 50 s); fitness rule: {results[0]['fitness_rule']}.")
    claim = Claim("The lowest cost is obtained by the GWO algorithm, scenario 4.", "GWO, scenario 4 (1.61788)",
                  f"{best[0].upper()}, scenario {best[1]} ({costs[best]:.4g})", best == ("gwo", 4), "our lowest of the twelve costs is GWO scenario 4")
    records = {"runs": [{k: v for k, v in r.items() if k != "history"} | {"history": r.get("history")} for r in results]}
    return ExperimentResult(figures=(_convergence(results),), claims=(claim,), tables=(table,), readings=_READINGS, records=records)
