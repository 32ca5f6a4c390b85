"""Run every registered paper experiment and write the report directory.

Output layout (``out``)::

    report.html                  self-contained report
    results.json                 claims, tables, provenance (configs, seeds, version)
    figures/<experiment>/<name>.png / .pdf
"""

from __future__ import annotations

import os
import pickle
import platform
import sys
import time
from dataclasses import asdict, dataclass
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Sequence

from ..version import __version__
from ..io.atomic import atomic_write_bytes
from ..io.rundir import dumps_finite, git_provenance
from ..law import LAWS
from . import experiments  # noqa: F401  (registers the experiments)
from .html import ExperimentOutcome, render_report
from .model import Budget, ExperimentResult
from .runs import report_progress
from .registry import experiment_names, get_experiment
from ..errors import InputError

__all__ = ["QUICK", "FULL", "ReproduceSummary", "reproduce"]

#: ``--quick``: one seed (each scenario's own), few optimiser iterations, 10 seeds for the ring rates.
QUICK = Budget(seeds=None, optimiser_iterations=20, rate_seeds=10)
#: The full run: five seeds per scenario, the paper's 500 optimiser iterations, seeds 0–999 for the ring rates.
FULL = Budget(seeds=(1, 2, 3, 4, 5), optimiser_iterations=500, rate_seeds=1000)


@dataclass(frozen=True)
class ReproduceSummary:
    """What :func:`reproduce` wrote and how long it took."""

    out: Path
    report: Path
    outcomes: tuple[ExperimentOutcome, ...]
    total_seconds: float

    @property
    def failed(self) -> list[str]:
        """Names of experiments that raised (under any law)."""
        return [o.experiment.name for o in self.outcomes if "error" in (o.status, *(x.status for x in o.laws))]


def _git_commit() -> str | None:
    """The commit of the checkout flockform runs from (the same rule as ``meta.json``), or ``None``."""
    git = git_provenance()
    return git["commit"] if git else None


def _run_one(name: str, budget: Budget, log: Callable[[str], None]) -> ExperimentOutcome:
    exp = get_experiment(name)
    law = budget.law
    label = f"{exp.paper_ref} {exp.name}" + ("" if law is None else f" [{law} law]")
    reason = exp.unavailable()
    if reason is not None:
        log(f"{label}: not available in this build ({reason})")
        return ExperimentOutcome(exp, "unavailable", reason=reason, law=law)
    log(f"{label}: running")
    start = time.perf_counter()
    try:
        result = exp.run(budget)
    except Exception as err:  # noqa: BLE001 - one failed experiment is reported, the others still run
        seconds = time.perf_counter() - start
        log(f"{label}: FAILED after {seconds:.1f} s: {type(err).__name__}: {err}")
        return ExperimentOutcome(exp, "error", reason=f"{type(err).__name__}: {err}", seconds=seconds, law=law)
    seconds = time.perf_counter() - start
    held = sum(c.held for c in result.claims)
    log(f"{label}: {held}/{len(result.claims)} claims held ({seconds:.1f} s)")
    return ExperimentOutcome(exp, "ok", result=result, seconds=seconds, law=law)


def _run_laws(name: str, budget: Budget, laws: Sequence[str], log: Callable[[str], None]) -> ExperimentOutcome:
    """Run one experiment under every law; the first law's outcome carries the others in ``laws``."""
    if not laws:
        return _run_one(name, budget, log)
    runs = [_run_one(name, replace(budget, law=law), log) for law in laws]
    if runs[0].status == "unavailable":
        return runs[0]
    return replace(runs[0], laws=tuple(runs[1:]))


def _results_json(outcomes: Sequence[ExperimentOutcome], meta: dict[str, Any]) -> bytes:
    items = []
    for o in outcomes:
        entry: dict[str, Any] = {"name": o.experiment.name, "title": o.experiment.title, "paper_ref": o.experiment.paper_ref,
                                 "status": o.status, "reason": o.reason, "seconds": o.seconds, "law": o.law}
        if o.laws:
            entry["other_laws"] = [
                {"law": x.law, "status": x.status, "reason": x.reason, "seconds": x.seconds}
                | ({"claims": [asdict(c) for c in x.result.claims], "records": x.result.records} if x.result is not None else {})
                for x in o.laws
            ]
        if o.result is not None:
            entry |= {
                "claims": [asdict(c) for c in o.result.claims],
                "tables": [asdict(t) for t in o.result.tables],
                "readings": [asdict(r) for r in o.result.readings],
                "figures": [f"figures/{o.experiment.name}/{f.name}.png" for f in o.result.figures],
                "records": o.result.records,
            }
        items.append(entry)
    return dumps_finite({"meta": meta, "experiments": items}, indent=1).encode("utf-8")


def reproduce(
    out: str | Path,
    quick: bool = False,
    only: Sequence[str] | None = None,
    budget: Budget | None = None,
    command: str | None = None,
    log: Callable[[str], None] = lambda msg: None,
    docs_url: str | None = None,
    resume: bool = False,
    progress: Callable[[str, int, int], Callable[[int, int], None] | None] | None = None,
    laws: Sequence[str] | None = None,
) -> ReproduceSummary:
    """Run the paper's experiments and write ``report.html``, ``results.json`` and the figures.

    After each experiment the report and ``results.json`` are rewritten with the
    experiments done so far, the others listed as *not run yet*, so an interrupted
    run leaves a readable partial report.

    Parameters
    ----------
    out : str or Path
        Output directory (created).
    quick : bool
        Use :data:`QUICK` instead of :data:`FULL`.
    only : sequence of str, optional
        Names of the experiments to run (default: all, in report order).
    budget : Budget, optional
        Overrides the budget chosen by ``quick`` (tests use short runs).
    command : str, optional
        Command line recorded in the report.
    log : callable
        Receives one progress line per experiment and law.
    docs_url : str, optional
        Published docs URL for the readings' links (see :func:`~flockform.report.html.render_report`).
    resume : bool
        Reuse every experiment that a previous call with the same budget and flockform
        version finished into ``out`` (its checkpoint in ``out/.checkpoints/``); run the rest.
    progress : callable, optional
        ``progress(name, k, n)`` is called as experiment ``k`` of ``n`` starts and may return
        a ``step(done, total)`` callback, which the experiment's simulations report to
        (see :func:`flockform.report.runs.run_for_report`).
    laws : sequence of str, optional
        The ``model.law`` values to run every experiment under (default: every
        law of :data:`flockform.law.LAWS`, the paper's first); the report shows
        held / not held per law beside the paper's claims, and the figures of
        the first law. An empty sequence runs each scenario with its own law.

    Returns
    -------
    ReproduceSummary
    """
    names = experiment_names() if only is None else list(only)
    for n in names:
        get_experiment(n)
    laws = tuple(LAWS) if laws is None else tuple(laws)
    unknown = [law for law in laws if law not in LAWS]
    if unknown:
        raise InputError(f"laws: unknown law {unknown[0]!r}; choose from {', '.join(LAWS)}")
    chosen = budget if budget is not None else (QUICK if quick else FULL)
    out = Path(out)
    started = datetime.now(timezone.utc)
    t0 = time.perf_counter()
    base_meta = {
        "version": __version__,
        "git_commit": _git_commit(),
        "mode": "custom" if budget is not None else ("quick" if quick else "full"),
        "budget": asdict(chosen),
        "laws": list(laws),
        "command": command or " ".join(sys.argv),
        "started": started.isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}",
    }
    report = out / "report.html"
    done: list[ExperimentOutcome] = []
    for k, name in enumerate(names):
        outcome = _load_checkpoint(out, name, chosen, laws) if resume else None
        if outcome is not None:
            log(f"{outcome.experiment.paper_ref} {name}: finished in an earlier run ({outcome.seconds:.1f} s), kept (--resume)")
        else:
            step = progress(name, k, len(names)) if progress is not None else None
            with report_progress(step):
                outcome = _run_laws(name, chosen, laws, log)
            if outcome.status == "ok":
                _save_checkpoint(out, outcome, chosen, laws)
        _write_figures(out, outcome)
        done.append(outcome)
        pending = [ExperimentOutcome(get_experiment(n), "pending") for n in names[k + 1:]]
        if pending:
            partial = base_meta | {"status": f"partial: {k + 1} of {len(names)} experiments done", "total_seconds": round(time.perf_counter() - t0, 1)}
            _write_report(out, [*done, *pending], partial, docs_url)
    total = time.perf_counter() - t0
    meta = base_meta | {"status": "complete", "total_seconds": round(total, 1)}
    _write_report(out, done, meta, docs_url)
    return ReproduceSummary(out=out, report=report, outcomes=tuple(done), total_seconds=total)


def _write_figures(out: Path, o: ExperimentOutcome) -> None:
    for fig in o.result.figures if o.result is not None else ():
        atomic_write_bytes(out / "figures" / o.experiment.name / f"{fig.name}.png", fig.png)
        if fig.pdf is not None:
            atomic_write_bytes(out / "figures" / o.experiment.name / f"{fig.name}.pdf", fig.pdf)


def _write_report(out: Path, outcomes: Sequence[ExperimentOutcome], meta: dict[str, Any], docs_url: str | None) -> None:
    atomic_write_bytes(out / "results.json", _results_json(outcomes, meta))
    atomic_write_bytes(out / "report.html", render_report(outcomes, meta, docs_url=docs_url).encode("utf-8"))


#: Checkpoints of finished experiments, for ``--resume`` (one pickle per experiment).
CHECKPOINTS = ".checkpoints"


def _checkpoint_key(budget: Budget, laws: Sequence[str]) -> dict[str, Any]:
    return {"version": __version__, "budget": asdict(budget), "laws": list(laws)}


def _plain(o: ExperimentOutcome) -> dict[str, Any]:
    """An outcome without its :class:`Experiment` (whose callables are not stored)."""
    return {"status": o.status, "result": o.result, "reason": o.reason, "seconds": o.seconds, "law": o.law}


def _save_checkpoint(out: Path, o: ExperimentOutcome, budget: Budget, laws: Sequence[str]) -> None:
    payload = {"key": _checkpoint_key(budget, laws), **_plain(o), "laws": [_plain(x) for x in o.laws]}
    atomic_write_bytes(out / CHECKPOINTS / f"{o.experiment.name}.pickle", pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))


def _load_checkpoint(out: Path, name: str, budget: Budget, laws: Sequence[str]) -> ExperimentOutcome | None:
    """The finished outcome of ``name`` saved by an earlier run with the same budget and version, else ``None``.

    A damaged or foreign checkpoint counts as missing: the experiment runs again.
    """
    path = out / CHECKPOINTS / f"{name}.pickle"
    try:
        payload = pickle.loads(path.read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError, ValueError):
        return None
    if not isinstance(payload, dict) or payload.get("key") != _checkpoint_key(budget, laws) or not isinstance(payload.get("result"), ExperimentResult):
        return None
    exp = get_experiment(name)
    try:
        others = tuple(ExperimentOutcome(exp, **x) for x in payload.get("laws", []))
        return ExperimentOutcome(exp, "ok", result=payload["result"], seconds=float(payload["seconds"]), law=payload.get("law"), laws=others)
    except (TypeError, ValueError, KeyError):
        return None
