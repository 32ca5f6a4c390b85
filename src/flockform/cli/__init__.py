"""Command-line interface of flockform (typer). Each command group is a module."""

from .app import app, entry, main
from . import run as _run  # noqa: F401  (registers run, scenarios, config, animate, plot-functions)
from . import reproduce as _reproduce  # noqa: F401,E402  (registers `flockform reproduce`)
from . import rings  # noqa: F401  (registers plan-rings)
from . import optimize as _optimize  # noqa: F401  (registers optimize)
from . import report as _report  # noqa: F401  (registers `flockform report`)
from . import study as _study  # noqa: F401,E402  (registers `flockform study formed`)

__all__ = ["app", "entry", "main"]
