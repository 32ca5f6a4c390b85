"""``flockform plan-rings`` (the ring planner, eqs. 8, 11–13) and ``flockform plot-ring-functions`` (Fig. 4)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ..io.atomic import ensure_dir
from .app import BadInput, app

if TYPE_CHECKING:  # NumPy is imported when a command runs, so `--help` stays fast
    from ..rings import RingPlan

__all__ = ["plan_rings_command", "plot_ring_functions_command", "format_plan"]


def _numbers(text: str, name: str, kind: type) -> list:
    try:
        return [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"--{name} must be a comma-separated list of {'integers' if kind is int else 'numbers'}; got {text!r}") from None


def format_plan(plan: RingPlan) -> str:
    """The plan as a plain-text table, one ring per line, and a summary line.

    Parameters
    ----------
    plan : RingPlan
    """
    head = f"{'ring':>4} {'N_i':>4} {'d_Li':>9} {'spacing':>8} {'d_Le_i':>9} {'r_Li':>9} {'gap':>8}"
    fmt = lambda v: "-" if v is None else f"{v:.4f}"  # noqa: E731
    lines = [head]
    for row in plan.table():
        lines.append(
            f"{row['ring']:>4} {row['count']:>4} {row['radius']:>9.4f} {row['spacing']:>8.4f} "
            f"{fmt(row['extra_distance']):>9} {fmt(row['cutoff']):>9} {fmt(row['gap']):>8}"
        )
    lines.append(
        f"d = {plan.spacing:.4f} (eq. 8), r = κd = {plan.kappa} × {plan.spacing:.4f} = {plan.interaction_range:.4f}, "
        f"d_eps = {plan.d_eps}, N = {plan.total}; Assumption 4 (eq. 13) holds: r < min gap {plan.gaps.min():.4f}"
    )
    return "\n".join(lines)


@app.command("plan-rings")
def plan_rings_command(
    first: int = typer.Option(..., "--first", help="agents on the first ring N_1 (>= 2)"),
    radius: float = typer.Option(..., "--radius", help="radius of the first ring d_L1 (> 0)"),
    counts: str = typer.Option(None, "--counts", help="agents on rings 2 … n, comma-separated, e.g. 11,18,26"),
    radii: str = typer.Option(None, "--radii", help="radii of rings 2 … n instead of --counts, comma-separated"),
    kappa: float = typer.Option(1.2, "--kappa", help="κ of the interaction range r = κd, 1 < κ < 2"),
    d_eps: float = typer.Option(1.5, "--d-eps", help="d_ε of eq. 12 (> 0)"),
    as_json: bool = typer.Option(False, "--json", help="print the table as JSON"),
) -> None:
    """Plan a multi-circle formation: spacing d, ring radii and counts, cut-offs r_Li, total N."""
    if (counts is None) == (radii is None):
        raise BadInput("give exactly one of --counts or --radii")
    from ..rings import plan_rings

    plan = plan_rings(
        first,
        radius,
        counts=_numbers(counts, "counts", int) if counts is not None else None,
        radii=_numbers(radii, "radii", float) if radii is not None else None,
        kappa=kappa,
        d_eps=d_eps,
    )
    if as_json:
        typer.echo(json.dumps({"spacing": plan.spacing, "kappa": plan.kappa, "d_eps": plan.d_eps, "total": plan.total, "rings": plan.table()}, indent=2))
    else:
        typer.echo(format_plan(plan))


@app.command("plot-ring-functions")
def plot_ring_functions_command(
    out: Path = typer.Option(Path("runs/functions"), "--out", "-o", help="Folder for fig4_multicircle (PNG and PDF)."),
    radii: str = typer.Option("5,10,15,20,25", "--radii", help="ring radii, comma-separated, increasing (Fig. 4: 5 … 25)"),
    kappa: float = typer.Option(1.2, "--kappa", help="cut-offs r_Li = κ d_Li of the first n − 1 rings, 1 < κ < 2"),
) -> None:
    """Draw the piecewise leader action and potential of eq. 9 (the paper's Fig. 4)."""
    from ..plots.rings import write_ring_function_figure

    values = _numbers(radii, "radii", float)
    if len(values) < 2 or any(b <= a for a, b in zip(values, values[1:])) or not values[0] > 0 or not all(map(math.isfinite, values)):
        raise BadInput(f"--radii must list at least two increasing positive finite radii; got {radii!r}")
    if not 1.0 < kappa < 2.0:
        raise BadInput(f"--kappa must lie in (1, 2); got {kappa}")
    if any(kappa * a >= b for a, b in zip(values, values[1:])):
        raise BadInput(f"--kappa {kappa}: each cut-off κ d_Li must stay below the next radius; radii {values}")
    ensure_dir(out, "--out")
    for p in write_ring_function_figure(out, radii=values, kappa=kappa):
        typer.echo(str(p))
