"""The ``artrack`` command line (Typer).

Each group of commands lives in a module of :mod:`artrack.cli` that
exposes ``register(app)``; this file only assembles them, so a new command is
one new module.

Errors: an :class:`~artrack.errors.ArtrackError` (bad input), a missing file
or an unknown name becomes ``error: <message>`` and exit code 2 (see
:func:`artrack.cli._common.user_errors`); anything else — a bug — becomes one
line naming the exception and exit code 1. No traceback reaches the terminal
unless ``artrack --debug ...`` is given. :func:`run` is the console script.
"""

from __future__ import annotations

import sys

import typer

from .. import __version__
from . import _common

app = typer.Typer(
    name="artrack",
    help="Articulated human-motion tracking with Gaussian-like spatial priors (Hauberg et al., ECCV 2010).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool):
    if value:
        typer.echo(f"artrack {__version__}")
        raise typer.Exit()


@app.callback()
def main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                      help="Print the version and exit."),
         debug: bool = typer.Option(False, "--debug", help="Show the full traceback of any error.")):
    """Articulated human-motion tracking with Gaussian-like spatial priors."""
    _common.set_debug(debug)


def run(argv: list[str] | None = None) -> None:
    """The ``artrack`` console script: the app, with unexpected errors as one line (exit 1) unless --debug."""
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        app(args=args, prog_name="artrack", standalone_mode=True)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        typer.secho("interrupted", fg=typer.colors.RED, err=True)
        raise SystemExit(130) from None
    except Exception as exc:  # a bug, not bad input: say so in one line
        if _common.debug_enabled() or "--debug" in args:
            raise
        typer.secho(f"internal error: {type(exc).__name__}: {_common.one_line(exc)} (run 'artrack --debug ...' "
                    f"for the traceback; please report it)", fg=typer.colors.RED, err=True)
        raise SystemExit(1) from None


def _register_all():
    import importlib
    import pkgutil
    from pathlib import Path

    package = __spec__.parent  # this package, also under ``python -m artrack.cli.app``: every module with register(app)
    for info in sorted(pkgutil.iter_modules([str(Path(__file__).parent)]), key=lambda i: i.name):
        module = importlib.import_module(f"{package}.{info.name}")
        if hasattr(module, "register"):
            module.register(app)


_register_all()

if __name__ == "__main__":  # pragma: no cover
    run()
