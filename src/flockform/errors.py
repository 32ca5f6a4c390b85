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
  * :class:`ResourceLimitError`: a request that would exceed the memory budget;
  * :class:`RunDirError`: a damaged or inconsistent run directory;

* :class:`InputTypeError` (a :class:`TypeError`): an argument of the wrong type;
* :class:`NumericalError` (an :class:`ArithmeticError`): non-finite numbers
  that are not the divergence of a simulated state;
* :class:`RunDirBusyError` (a :class:`RuntimeError`): another process is
  writing the run directory.

The command line maps them to exit codes (``docs/cli.md``):

============================  =========  ==========================================
exception                     exit code  meaning
============================  =========  ==========================================
:class:`ConfigError`          2          an invalid scenario configuration
:class:`ResourceLimitError`   2          the request would exceed the memory budget
:class:`RunDirError`          2          a run directory is damaged or inconsistent
:class:`NumericalError`       3          a computation produced non-finite numbers
:class:`RunDirBusyError`      4          another process is writing the run directory
============================  =========  ==========================================

A simulation whose state blows up is not an exception: it is a *result*
(``status = "diverged"``, see :func:`flockform.engine.simulate`); the CLI
gives such a run exit code 3 too.

>>> from flockform.errors import ConfigError, FlockformError
>>> issubclass(ConfigError, FlockformError) and issubclass(ConfigError, ValueError)
True
"""

from __future__ import annotations

__all__ = [
    "FlockformError",
    "InputError",
    "ConfigError",
    "RingPlanError",
    "UsageError",
    "ResourceLimitError",
    "RunDirError",
    "InputTypeError",
    "NumericalError",
    "RunDirBusyError",
]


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


class ResourceLimitError(InputError):
    """A run that would need more memory than the budget; the message states the bound."""


class RunDirError(InputError):
    """A run directory that is damaged, incomplete or inconsistent; the message names the file."""


class InputTypeError(FlockformError, TypeError):
    """An argument of the wrong type; the message names it and the expected type."""


class NumericalError(FlockformError, ArithmeticError):
    """A numerical failure (non-finite values) that is not the divergence of a simulated state."""


class RunDirBusyError(FlockformError, RuntimeError):
    """Another flockform process holds the lock of the run directory."""
