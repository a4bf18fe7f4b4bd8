"""Helpers shared by the command modules: errors as clean messages, JSON output."""

from __future__ import annotations

from contextlib import contextmanager

import typer


@contextmanager
def user_errors():
    """Turn ValueError/OSError/KeyError into a one-line message and exit code 2."""
    try:
        yield
    except (ValueError, OSError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        typer.secho(f"error: {msg}", fg=typer.colors.RED, err=True)
        raise typer.Exit(2) from None


from .._json import dumps, write_json  # noqa: F401  (re-exported for the command modules)
