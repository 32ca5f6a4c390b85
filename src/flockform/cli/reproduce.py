"""``flockform reproduce``: re-run every experiment of the paper into one HTML report."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Optional

import typer

from ..io.atomic import ensure_dir
from ..law import LAWS
from .app import BadInput, app
from .progress import ExperimentBars


@app.command()
def reproduce(
    ctx: typer.Context,
    quick: bool = typer.Option(False, "--quick", help="One seed and few optimiser iterations (under 10 minutes on 2 cores)."),
    out: Path = typer.Option(Path("runs/reproduce"), "--out", help="Output directory for report.html, results.json and figures/."),
    only: Optional[list[str]] = typer.Option(None, "--only", help="Run only this experiment (repeatable); see --list."),
    list_: bool = typer.Option(False, "--list", help="List the experiments and whether this build can run them, then exit."),
    resume: bool = typer.Option(False, "--resume", help="Keep the experiments an earlier run into the same --out finished (same budget and version); run the rest."),
    docs_url: Optional[str] = typer.Option(None, "--docs-url", help="Published flockform docs URL (http/https): the readings link there. Default: no links, the readings' text is in the page."),
    law: Optional[list[str]] = typer.Option(None, "--law", help="Run under this model.law only (repeatable); default: every law (" + ", ".join(LAWS) + ")."),
) -> None:
    """Run the paper's experiments under each control law and write a self-contained report (report.html)."""
    from ..report import experiment_names, get_experiment
    from ..report import reproduce as run_reproduce

    if list_:
        for e in map(get_experiment, experiment_names()):
            reason = e.unavailable()
            typer.echo(f"{e.name:28s} {e.paper_ref:18s} {'ok' if reason is None else 'not available: ' + reason}")
        return
    unknown = [n for n in only or [] if n not in experiment_names()]
    if unknown:
        raise BadInput(f"--only: unknown experiment(s) {', '.join(unknown)}; choose from: {', '.join(experiment_names())}")
    if docs_url is not None and not docs_url.startswith(("http://", "https://")):
        raise BadInput(f"--docs-url must be an absolute http(s) URL; got {docs_url!r}")
    bad_law = [x for x in law or [] if x not in LAWS]
    if bad_law:
        raise BadInput(f"--law must be one of {', '.join(LAWS)}; got {bad_law[0]!r}")
    ensure_dir(out, "--out")
    with ExperimentBars() as bars:
        summary = run_reproduce(
            out,
            quick=quick,
            only=only or None,
            command=shlex.join((ctx.obj or {}).get("argv", sys.argv)),
            log=bars.log,
            docs_url=docs_url,
            resume=resume,
            progress=bars.start,
            laws=law or None,
        )
    typer.echo(f"report: {summary.report}")
    typer.echo(f"{'quick' if quick else 'full'} run took {summary.total_seconds:.1f} s")
    if summary.failed:
        typer.echo(f"failed experiments: {', '.join(summary.failed)}", err=True)
        raise typer.Exit(1)
