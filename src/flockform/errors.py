"""The errors flockform raises on purpose.

Every check of user input (a config table, a CLI option, an argument of a
public function) raises a subclass of :class:`FlockformError`, which also
subclasses the matching builtin, so ``except ValueError`` keeps working.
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
"""

from __future__ import annotations

__all__ = ["FlockformError", "ConfigError", "ResourceLimitError", "NumericalError", "RunDirError", "RunDirBusyError"]


class FlockformError(Exception):
    """Base class of every error flockform raises on purpose."""


class ConfigError(FlockformError, ValueError):
    """An invalid scenario configuration; the message names the key and the allowed values."""


class ResourceLimitError(FlockformError, ValueError):
    """A run that would need more memory than the budget; the message states the bound."""


class NumericalError(FlockformError, ArithmeticError):
    """A numerical failure (non-finite values) that is not the divergence of a simulated state."""


class RunDirError(FlockformError, ValueError):
    """A run directory that is damaged, incomplete or inconsistent; the message names the file."""


class RunDirBusyError(FlockformError, RuntimeError):
    """Another flockform process holds the lock of the run directory."""
