"""The paper-reproduction report: experiments, claims, figures and an interactive viewer.

``flockform reproduce`` calls :func:`reproduce`. Experiments live in
:mod:`flockform.report.experiments` and register themselves with
:func:`~flockform.report.registry.experiment`.
"""

from .model import Budget, Claim, Experiment, ExperimentResult, Figure, Reading, Table, Viewer
from .registry import EXPERIMENTS, experiment, experiment_names, get_experiment
from .reproduce import FULL, QUICK, ReproduceSummary, reproduce
from .viewer import viewer_payload

__all__ = [
    "Budget", "Claim", "Experiment", "ExperimentResult", "Figure", "Reading", "Table", "Viewer",
    "EXPERIMENTS", "experiment", "experiment_names", "get_experiment",
    "FULL", "QUICK", "ReproduceSummary", "reproduce", "viewer_payload",
]
