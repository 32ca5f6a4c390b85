"""The typer application and the entry point that turns errors into exit codes.

Exit codes: 0 success, 2 bad input (invalid configuration or arguments, one
line on stderr, no traceback), 1 internal error, 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import sys

import typer

from ..errors import ConfigError, UsageError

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


#: Raised by commands for invalid user input; reported with exit code 2.
BadInput = UsageError


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 ok, 2 bad input, 1 internal error)."""
    try:
        app(args=argv, standalone_mode=False, obj={"argv": ["flockform", *(sys.argv[1:] if argv is None else argv)]})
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
