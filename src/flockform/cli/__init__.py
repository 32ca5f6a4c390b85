"""Command-line interface of flockform (typer). Each command group is a module."""

from .app import app, entry, main

__all__ = ["app", "entry", "main"]
from . import optimize as _optimize  # noqa: E402,F401  (registers `flockform optimize`)
