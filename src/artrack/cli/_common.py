"""Helpers shared by the command modules: errors as clean messages, progress bars, JSON output."""

from __future__ import annotations

import sys
from contextlib import contextmanager

import typer

from ._options import joint_map_option, scale_units_option  # noqa: F401  (re-exported for the command modules)
from ._text import MESSAGE_LIMIT, PATH_LIMIT, safe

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
    file's problem, not the code's) prints as a ``warning: FILE:LINE: ...`` line, and every other warning
    of artrack's own (a lost track, a subject out of view) as ``warning: ...``, without the source line.
    Both are printed through :func:`~artrack.cli._text.safe`: the names and paths they carry cannot
    drive the terminal, and the line stays one line of at most ``MESSAGE_LIMIT`` characters.
    """
    import warnings

    from ..errors import BVHWarning

    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, BVHWarning) or _ours(category):  # told to the user: no source line
            typer.secho(f"warning: {safe(message, MESSAGE_LIMIT)}", fg=typer.colors.YELLOW, err=True)
        else:  # a library's warning, with its source line; its text may still carry a name from a file
            original(safe(message, MESSAGE_LIMIT), category, filename, lineno, file, line)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = show
            yield
    except (ValueError, OSError, KeyError) as exc:
        if _DEBUG:
            raise
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        typer.secho(f"error: {one_line(msg)}", fg=typer.colors.RED, err=True)
        raise typer.Exit(2) from None


def _ours(category) -> bool:
    """Whether a warning's class is artrack's own (a lost track, a subject out of view or out of a sensor's
    range, a frame skipped): a message for the user, printed without the source line that raised it."""
    return getattr(category, "__module__", "").split(".")[0] == "artrack"


def one_line(message) -> str:
    """An error message as one terminal-safe line: a line break or control character it carries (from a
    name or a value in a file) is shown escaped, and the whole is cut to ``MESSAGE_LIMIT`` characters."""
    return safe(message, MESSAGE_LIMIT)


class ProgressBar:
    """A rich progress bar on a terminal, nothing elsewhere or with --quiet.

    The description (``tracking CLIP``) is printed as text, never as Rich markup: a clip's name is the user's.
    """

    def __init__(self, total: int, description: str, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.total = total
        self.description = description

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
            self._p = Progress(TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(),
                               TimeRemainingColumn(), transient=True)
            self._p.__enter__()
            self._task = self._p.add_task(safe(self.description, PATH_LIMIT), total=self.total)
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
    from ..core.joint_map import MAPPED_POINTS
    from ..errors import ConfigError
    from ..io._reading import parse_toml, read_input_text, shorten

    try:  # a regular file only, never blocking, at most JOINT_MAP_MAX_BYTES, nested at most MAX_NESTING deep
        text = read_input_text(path, "joint map", error=ConfigError)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the joint map: {exc.strerror or exc}") from None
    data = parse_toml(text, path, ConfigError, message="not a TOML file")
    if set(data) == {"joint_map"} and isinstance(data["joint_map"], dict):
        data = data["joint_map"]
    for key, value in data.items():
        if key not in MAPPED_POINTS:
            raise ConfigError(f"{path}: key {shorten(key)} is not a point of the tracking model; its points are "
                              f"{list(MAPPED_POINTS)}")
        if not isinstance(value, str):
            raise ConfigError(f"{path}: {key} must be a joint name (a string), got {shorten(value)}")
    return dict(data)


def read_motion(bvh, joint_map=None, scale_units=None, strict: bool = False):
    """The clip a command was given, read with its --joint-map, --scale-units (None stays None)."""
    if bvh is None:
        given = [name for name, v in (("--joint-map", joint_map), ("--scale-units", scale_units)) if v is not None]
        if given:  # they describe a BVH file: given without one, they would be ignored without a word
            from ..errors import ArgumentError

            raise ArgumentError(f"{' and '.join(given)} describe{'s' if len(given) == 1 else ''} a BVH clip; "
                                "give the clip too")
        return None
    from ..io.bvh import read_bvh

    return read_bvh(bvh, scale=scale_units, strict=strict, joint_map=load_joint_map(joint_map))


from ..io._json import dumps, write_json  # noqa: F401, E402  (re-exported for the command modules)
