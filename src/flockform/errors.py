"""The errors flockform raises for bad input.

Every check of user input (a config table, a CLI option, an argument of a
public function) raises a subclass of :class:`FlockformError`, which also
subclasses the matching builtin, so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = ["FlockformError", "ConfigError"]


class FlockformError(Exception):
    """Base class of every error flockform raises on purpose."""


class ConfigError(FlockformError, ValueError):
    """An invalid scenario configuration; the message names the key and the allowed values."""
