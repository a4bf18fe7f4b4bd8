"""Helpers shared by the command modules: errors as clean messages, progress bars, JSON output."""

from __future__ import annotations

import sys
from contextlib import contextmanager

import typer


_DEBUG = False


def set_debug(on: bool) -> None:
    """``artrack --debug``: let every error through with its traceback."""
    global _DEBUG
    _DEBUG = bool(on)


def debug_enabled() -> bool:
    return _DEBUG


@contextmanager
def user_errors():
    """Turn bad input into a one-line message and exit code 2 (the traceback only with --debug).

    Bad input is an :class:`~artrack.errors.ArtrackError` (and any other
    ``ValueError``), an ``OSError`` (a missing or unreadable file) or a
    ``KeyError`` (an unknown name).
    """
    try:
        yield
    except (ValueError, OSError, KeyError) as exc:
        if _DEBUG:
            raise
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        typer.secho(f"error: {msg}", fg=typer.colors.RED, err=True)
        raise typer.Exit(2) from None


class ProgressBar:
    """A rich progress bar on a terminal, nothing elsewhere or with --quiet."""

    def __init__(self, total: int, description: str, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.total = total
        self.description = description

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
            self._p = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                               TimeRemainingColumn(), transient=True)
            self._p.__enter__()
            self._task = self._p.add_task(self.description, total=self.total)
        return self

    def __call__(self, *_):
        if self.enabled:
            self._p.advance(self._task)

    def __exit__(self, *exc):
        if self.enabled:
            self._p.__exit__(*exc)
        return False


from ..io._json import dumps, write_json  # noqa: F401  (re-exported for the command modules)
