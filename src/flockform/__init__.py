"""flockform: flocking-based circular and polygon formation control.

An implementation of Seyed Sajadi & Atrianfar, "Dynamic circular formation of
multi-agent systems with obstacle avoidance and size scaling: a flocking
approach", on top of Olfati-Saber's flocking algorithms (IEEE TAC 2006).
"""

from .version import __version__
from .terms.control import AlphaTerm, GammaTerm, SingleCircleAction, StepContext
from .terms.backends import default_terms
from .engine.reference import simulate, step
from .supervisors.failures import FailureSchedule
from .formation import Formation
from .geometry import interaction_range, polygon_spacing
from .leader import Stationary, StationaryThenConstant, Waypoints
from .scenario.runner import ScenarioResult, reformation_report, run_scenario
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
    "step",
]
