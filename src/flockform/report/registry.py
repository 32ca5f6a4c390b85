"""The registry of paper experiments; each experiment module registers itself.

Adding an experiment is one decorated function::

    @experiment("fig-7", "Polygon formation with failures", "Fig. 7",
                scenarios=("polygon-failures",))
    def polygon_failures(budget: Budget) -> ExperimentResult:
        ...

An experiment whose built-in scenarios or modules are missing from this build is
listed in the report as "not available in this build", with the reason.
"""

from __future__ import annotations

import importlib.util
import re
from typing import Callable

from ..scenario.builtin import scenario_names
from .model import Budget, Experiment, ExperimentResult
from ..errors import InputError

__all__ = ["EXPERIMENTS", "experiment", "get_experiment", "experiment_names"]

#: Registered experiments, in the order they appear in the report.
EXPERIMENTS: list[Experiment] = []

_NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")


def _find_spec_safe(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def experiment(
    name: str,
    title: str,
    paper_ref: str,
    scenarios: tuple[str, ...] = (),
    modules: tuple[str, ...] = (),
    order: float = 100.0,
) -> Callable[[Callable[[Budget], ExperimentResult]], Callable[[Budget], ExperimentResult]]:
    """Register ``run(budget) -> ExperimentResult`` as a report experiment.

    Parameters
    ----------
    name : str
        Unique identifier, ``[a-z0-9-]+``.
    title, paper_ref : str
    scenarios : tuple of str
        Built-in scenarios the experiment needs.
    modules : tuple of str
        Dotted modules the experiment needs (features merged from other branches).
    order : float
        Position in the report (the paper's figure number fits); ties keep registration order.
    """
    if not _NAME.match(name):
        raise InputError(f"experiment name must match [a-z0-9-]+; got {name!r}")
    if any(e.name == name for e in EXPERIMENTS):
        raise InputError(f"experiment {name!r} is already registered")

    def unavailable() -> str | None:
        have = set(scenario_names())
        lost = [f"built-in scenario {s!r}" for s in scenarios if s not in have]
        lost += [f"module {m!r}" for m in modules if not _find_spec_safe(m)]
        return None if not lost else "this build lacks " + ", ".join(lost)

    def register(run: Callable[[Budget], ExperimentResult]) -> Callable[[Budget], ExperimentResult]:
        EXPERIMENTS.append(Experiment(name=name, title=title, paper_ref=paper_ref, run=run, unavailable=unavailable, order=order))
        EXPERIMENTS.sort(key=lambda e: e.order)
        return run

    return register


def experiment_names() -> list[str]:
    """Names of the registered experiments, in report order."""
    return [e.name for e in EXPERIMENTS]


def get_experiment(name: str) -> Experiment:
    """The registered experiment ``name``; ``ValueError`` naming the choices otherwise.

    Parameters
    ----------
    name : str
    """
    for e in EXPERIMENTS:
        if e.name == name:
            return e
    raise InputError(f"unknown experiment {name!r}; choose from: {', '.join(experiment_names())}")
