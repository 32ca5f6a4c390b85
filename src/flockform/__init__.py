"""flockform: flocking-based circular and polygon formation control.

An implementation of Seyed Sajadi & Atrianfar, "Dynamic circular formation of
multi-agent systems with obstacle avoidance and size scaling: a flocking
approach", on top of Olfati-Saber's flocking algorithms (IEEE TAC 2006).

The names below are imported on first use (PEP 562), so ``import flockform``
and the CLI's ``--help`` do not pay for NumPy, pydantic, SciPy or numba.
"""

from importlib import import_module

from .version import __version__

#: Public name -> module that defines it.
_LAZY = {
    "AlphaTerm": "terms.control",
    "GammaTerm": "terms.control",
    "SingleCircleAction": "terms.control",
    "StepContext": "terms.control",
    "default_terms": "terms.backends",
    "simulate": "engine.reference",
    "step": "engine.reference",
    "FailureSchedule": "supervisors.failures",
    "Formation": "formation",
    "interaction_range": "geometry",
    "polygon_spacing": "geometry",
    "Stationary": "leader",
    "StationaryThenConstant": "leader",
    "Waypoints": "leader",
    "ScenarioResult": "scenario.runner",
    "reformation_report": "scenario.runner",
    "run_scenario": "scenario.runner",
    "Run": "io",
    "load_run": "io",
    "BatchParams": "params",
    "ControllerParams": "params",
    "Gains": "params",
    "ShapeParams": "params",
    "State": "state",
    "Trajectory": "trajectory",
}


def __getattr__(name: str):
    """Import a public name's module on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'flockform' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
