"""The ``artrack`` command line (Typer).

Each group of commands lives in a module of :mod:`artrack.cli` that
exposes ``register(app)``; this file only assembles them, so a new command is
one new module.
"""

from __future__ import annotations

import typer

from .. import __version__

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
                                      help="Print the version and exit.")):
    """Articulated human-motion tracking with Gaussian-like spatial priors."""


def _register_all():
    import importlib
    import pkgutil

    from .. import cli as commands  # this package: every module with register(app)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(app)


_register_all()

if __name__ == "__main__":  # pragma: no cover
    app()
