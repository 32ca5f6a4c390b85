"""Running built-in scenarios within a report :class:`~flockform.report.model.Budget`."""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, Callable, Iterator

from ..scenario.runner import ScenarioResult, run_scenario
from ..scenario.builtin import get_config
from .model import Budget

__all__ = ["run_for_report", "run_record", "report_progress"]

#: The ``step(done, total)`` callback of the experiment running now (see :func:`report_progress`).
_PROGRESS: ContextVar[Callable[[int, int], None] | None] = ContextVar("flockform_report_progress", default=None)


@contextmanager
def report_progress(step: Callable[[int, int], None] | None) -> Iterator[None]:
    """Within the block, :func:`run_for_report` reports its simulation steps to ``step``.

    Parameters
    ----------
    step : callable or None
        ``step(done, total)`` receives the simulation steps done and due; ``None`` reports nothing.
    """
    token = _PROGRESS.set(step)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


def run_for_report(name: str, budget: Budget, overrides: dict[str, Any] | None = None) -> ScenarioResult:
    """Run built-in scenario ``name`` for the budget's seeds and a fraction of its duration.

    Parameters
    ----------
    name : str
        Built-in scenario.
    budget : Budget
        ``seeds`` (default: the scenario's own seed), ``time_scale`` (fraction of
        ``simulation.t_final``) and ``law`` (``model.law``, default the scenario's own).
    overrides : dict, optional
        Further dotted overrides.
    """
    extra = dict(overrides or {})
    if budget.law is not None:
        extra["model.law"] = budget.law
    cfg = get_config(name, extra)
    if budget.time_scale < 1.0:
        extra["simulation.t_final"] = cfg.simulation.t_final * budget.time_scale
    seeds = list(budget.seeds) if budget.seeds is not None else [cfg.seed]
    return run_scenario(name, seeds=seeds, overrides=extra or None, progress=_PROGRESS.get())


def run_record(result: ScenarioResult) -> dict[str, Any]:
    """Provenance of a scenario run for ``results.json``: config, seeds and metrics.

    Parameters
    ----------
    result : ScenarioResult
    """
    return {"config": result.config.model_dump(mode="json"), "seeds": result.seeds, "metrics": result.metrics}
