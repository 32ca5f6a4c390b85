"""The typer application and the entry point that turns errors into exit codes.

Exit codes (``docs/cli.md``), each with one line on stderr and no traceback:

=====  =====================================================================
0      success
1      internal error (a bug: please report the line)
2      bad input: invalid configuration or arguments, a damaged run
       directory, or a request above the memory budget; nothing was written
3      numerical failure: a simulated state diverged (the run directory is
       written, ``meta.json`` status ``diverged``) or another computation
       produced non-finite numbers
4      the run directory is being written by another flockform process
130    interrupted (Ctrl-C)
=====  =====================================================================
"""

from __future__ import annotations

import sys

import typer
import typer.core

from ..errors import ConfigError, NumericalError, RunDirBusyError, UsageError
from ..version import __version__

# typer vendors click privately; its usage-error base class is reached through
# the public ``typer.BadParameter`` instead of a private import.
_UsageError = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")

app = typer.Typer(
    name="flockform",
    help="Flocking-based circular formation control (Seyed Sajadi & Atrianfar).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _flags_display_as_flags() -> None:
    """Show on/off options (``--animate``, ``--help``) without a value type in ``--help``.

    typer's rich help prints ``<bool>`` beside every option, flags included, which
    reads as if the flag took a value (``--animate true`` is rejected). A flag takes
    none, so its type column is left empty, as click's own help does.
    """
    original = typer.core.TyperOption.display_type_rich
    if getattr(original, "_flockform_flags", False):
        return

    def display_type_rich(self, ctx):  # noqa: ANN001 - typer's signature
        return None if self.is_flag and not self.count else original(self, ctx)

    display_type_rich._flockform_flags = True  # type: ignore[attr-defined]
    typer.core.TyperOption.display_type_rich = display_type_rich  # type: ignore[method-assign]


_flags_display_as_flags()


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"flockform {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True, help="Print the flockform version and exit."),
) -> None:
    """Flocking-based circular formation control (Seyed Sajadi & Atrianfar)."""


#: Raised by commands for invalid user input; reported with exit code 2.
BadInput = UsageError


#: Exit code of a diverged run or another numerical failure.
EXIT_NUMERICAL = 3
#: Exit code when another process holds the run directory's lock.
EXIT_BUSY = 4


class Diverged(Exception):
    """Raised by a command after writing a run in which a member diverged; exit code 3."""


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (see the module docstring)."""
    try:
        app(args=argv, standalone_mode=False, obj={"argv": ["flockform", *(sys.argv[1:] if argv is None else argv)]})
    except (Diverged, NumericalError, FloatingPointError) as err:
        typer.echo(f"error: {err}", err=True)
        return EXIT_NUMERICAL
    except RunDirBusyError as err:
        typer.echo(f"error: {err}", err=True)
        return EXIT_BUSY
    except MemoryError:
        typer.echo("error: out of memory; the estimate of docs/cli.md (resource limits) did not cover this request: "
                   "run fewer seeds or agents at once", err=True)
        return 1
    except (ConfigError, BadInput, ValueError) as err:
        typer.echo(f"error: {err}", err=True)
        return 2
    except _UsageError as err:
        typer.echo(f"error: {err.format_message()}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except typer.Exit as err:
        return int(err.exit_code or 0)
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except SystemExit as err:
        return int(err.code or 0)
    except Exception as err:  # noqa: BLE001 - the CLI reports internal errors in one line
        typer.echo(f"internal error: {type(err).__name__}: {err}", err=True)
        return 1
    return 0


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
