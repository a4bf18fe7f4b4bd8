"""The ``artrack`` command line: the Typer app (:mod:`.app`) and one module a command group.

Each command module exposes ``register(app)``. Modules import their heavy
dependencies inside the command functions so that ``artrack --help`` stays fast.
"""

from .app import app, run

__all__ = ["app", "run"]
