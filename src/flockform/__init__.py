"""flockform: flocking-based circular and polygon formation control.

An implementation of Seyed Sajadi & Atrianfar, "Dynamic circular formation of
multi-agent systems with obstacle avoidance and size scaling: a flocking
approach", on top of Olfati-Saber's flocking algorithms (IEEE TAC 2006).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("flockform")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

from .control import AlphaTerm, GammaTerm, SingleCircleAction, StepContext
from .engine import default_terms, simulate
from .failures import FailureSchedule
from .formation import Formation
from .geometry import interaction_range, polygon_spacing
from .leader import Stationary, StationaryThenConstant, Waypoints
from .runner import ScenarioResult, reformation_report, run_scenario
from .io import Run, load_run
from .params import BatchParams, ControllerParams, Gains, ShapeParams
from .state import State
from .trajectory import Trajectory

__all__ = [
    "__version__",
    "Run",
    "load_run",
    "ScenarioResult",
    "reformation_report",
    "run_scenario",
    "AlphaTerm",
    "BatchParams",
    "ControllerParams",
    "FailureSchedule",
    "Formation",
    "GammaTerm",
    "Gains",
    "ShapeParams",
    "SingleCircleAction",
    "State",
    "Stationary",
    "StationaryThenConstant",
    "StepContext",
    "Trajectory",
    "Waypoints",
    "default_terms",
    "interaction_range",
    "polygon_spacing",
    "simulate",
]
