"""``flockform report``: one self-contained HTML page for one or several run directories."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import typer

from .app import BadInput, app


@app.command("report")
def report(
    ctx: typer.Context,
    run_dirs: list[Path] = typer.Argument(..., help="Run directories written by `flockform run` (one or several)."),
    out: Path = typer.Option(Path("report.html"), "--out", "-o", help="The HTML file to write."),
    max_frames: int = typer.Option(300, "--max-frames", min=2, max=5000, help="Frames per viewer, 2-5000, evenly spaced in time."),
    max_seeds: int = typer.Option(4, "--max-seeds", min=1, help="Seeds per run that get figures and a viewer (the tables list every seed), >= 1."),
) -> None:
    """Write one self-contained HTML report (figures, metrics, config, viewer) of run directories; several runs are compared."""
    from ..report.run_report import write_run_report

    if out.exists() and out.is_dir():
        raise BadInput(f"--out {out}: is a directory; give the path of an .html file")
    if not out.parent.exists():
        raise BadInput(f"--out {out}: folder {out.parent} does not exist")
    if len(set(p.resolve() for p in run_dirs)) != len(run_dirs):
        raise BadInput("RUN_DIR: a run directory is given twice")
    try:
        summary = write_run_report(run_dirs, out, command=shlex.join((ctx.obj or {}).get("argv", sys.argv)),
                                   max_frames=max_frames, max_members=max_seeds)
    except FileNotFoundError as err:
        raise BadInput(str(err)) from None
    typer.echo(f"report: {summary.out} ({len(summary.runs)} run{'s' if len(summary.runs) > 1 else ''}, {summary.members} seed{'s' if summary.members > 1 else ''})")
