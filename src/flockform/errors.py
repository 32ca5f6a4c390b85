"""The one error hierarchy of flockform.

Every check of user input (a config table, a CLI option, an argument of a
public function) raises a subclass of :class:`FlockformError`. Each class
also subclasses the matching builtin, so ``except ValueError`` keeps working:

* :class:`InputError` (a :class:`ValueError`): a value outside its allowed
  range; the message names the argument or key and the allowed values;

  * :class:`ConfigError`: a key of a scenario configuration;

    * :class:`RingPlanError`: an infeasible multi-circle plan;

  * :class:`UsageError`: a command-line option (``flockform.cli.app.BadInput``
    is the same class);

* :class:`InputTypeError` (a :class:`TypeError`): an argument of the wrong type.

>>> from flockform.errors import ConfigError, FlockformError
>>> issubclass(ConfigError, FlockformError) and issubclass(ConfigError, ValueError)
True
"""

from __future__ import annotations

__all__ = ["FlockformError", "InputError", "ConfigError", "RingPlanError", "UsageError", "InputTypeError"]


class FlockformError(Exception):
    """Base class of every error flockform raises on purpose."""


class InputError(FlockformError, ValueError):
    """A value outside its allowed range; the message names it and the allowed values."""


class ConfigError(InputError):
    """An invalid scenario configuration; the message names the key and the allowed values."""


class RingPlanError(ConfigError):
    """An infeasible ring plan; the message names the rings and the numbers."""


class UsageError(InputError):
    """A bad command-line option or argument; the message names it."""


class InputTypeError(FlockformError, TypeError):
    """An argument of the wrong type; the message names it and the expected type."""
