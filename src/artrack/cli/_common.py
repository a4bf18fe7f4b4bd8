"""Helpers shared by the command modules: errors as clean messages, progress bars, JSON output."""

from __future__ import annotations

import sys
from contextlib import contextmanager

import typer

from ._options import joint_map_option, scale_units_option  # noqa: F401  (re-exported for the command modules)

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
    ``KeyError`` (an unknown name). A :class:`~artrack.errors.BVHWarning` (a
    file's problem, not the code's) prints as a ``warning: FILE:LINE: ...`` line.
    """
    import warnings

    from ..errors import BVHWarning

    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, BVHWarning):  # the file's problem, not the code's: no source line
            typer.secho(f"warning: {message}", fg=typer.colors.YELLOW, err=True)
        else:
            original(message, category, filename, lineno, file, line)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = show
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


def load_joint_map(path) -> dict | None:
    """``{model point: joint name}`` from a TOML file (top-level keys or a ``[joint_map]`` table)."""
    if path is None:
        return None
    import tomllib

    from ..core.joint_map import MAPPED_POINTS
    from ..errors import ConfigError

    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the joint map: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not a TOML file: {exc}") from None
    if set(data) == {"joint_map"} and isinstance(data["joint_map"], dict):
        data = data["joint_map"]
    for key, value in data.items():
        if key not in MAPPED_POINTS:
            raise ConfigError(f"{path}: key {key!r} is not a point of the tracking model; its points are "
                              f"{list(MAPPED_POINTS)}")
        if not isinstance(value, str):
            raise ConfigError(f"{path}: {key} must be a joint name (a string), got {value!r}")
    return dict(data)


def read_motion(bvh, joint_map=None, scale_units=None, strict: bool = False):
    """The clip a command was given, read with its --joint-map, --scale-units (None stays None)."""
    if bvh is None:
        return None
    from ..io.bvh import read_bvh

    return read_bvh(bvh, scale=scale_units, strict=strict, joint_map=load_joint_map(joint_map))


from ..io._json import dumps, write_json  # noqa: F401, E402  (re-exported for the command modules)
