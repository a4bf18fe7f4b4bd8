"""Helpers shared by the command modules: errors as clean messages, JSON output."""

from __future__ import annotations

import json
import sys
from contextlib import contextmanager

import numpy as np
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


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps(obj) -> str:
    return json.dumps(obj, indent=2, default=_default)


def write_json(path, obj) -> None:
    with open(path, "w") as fh:
        fh.write(dumps(obj) + "\n")


def stdout_is_terminal() -> bool:
    return sys.stdout.isatty()
