"""Exceptions of flockform that are neither bad configuration nor programming errors.

Each subclasses the builtin it refines, so ``except ValueError`` /
``except ArithmeticError`` callers keep working. The command line maps them
to exit codes (``docs/cli.md``):

========================  =========  ==============================================
exception                 exit code  meaning
========================  =========  ==============================================
:class:`ResourceLimitError`  2       the request would exceed the memory budget
:class:`NumericalError`      3       a computation produced non-finite numbers
:class:`RunDirError`         2       a run directory is damaged or inconsistent
:class:`RunDirBusyError`     4       another process is writing the run directory
========================  =========  ==============================================

A simulation whose state blows up is not an exception: it is a *result*
(``status = "diverged"``, see :mod:`flockform.engine`); the CLI gives such a
run exit code 3 too.
"""

from __future__ import annotations

__all__ = ["ResourceLimitError", "NumericalError", "RunDirError", "RunDirBusyError"]


class ResourceLimitError(ValueError):
    """A run that would need more memory than the budget; the message states the bound."""


class NumericalError(ArithmeticError):
    """A numerical failure (non-finite values) that is not the divergence of a simulated state."""


class RunDirError(ValueError):
    """A run directory that is damaged, incomplete or inconsistent; the message names the file."""


class RunDirBusyError(RuntimeError):
    """Another flockform process holds the lock of the run directory."""
