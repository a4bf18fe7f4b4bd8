"""Text from files and paths made safe for the terminal: shown, never obeyed.

A joint name, a clip's file name or an ``--out`` path is the user's (or a
stranger's) text. Printed raw, ``ESC ] 0 ; ... BEL`` retitles the terminal and
``ESC [ 2 J`` clears it; printed through Rich, ``[blink]`` is markup and
``[/b]`` raises a MarkupError. :func:`safe` shows every control character as
a visible escape (``\\x1b``), a byte of a file name that is not UTF-8 as
``\\xff`` (the surrogate Python decoded it to), and cuts long text to a limit;
:func:`markup_safe` adds Rich's markup escaping for whatever Rich prints
(``console.print``, a Table's title and cells, a progress bar's description).
``typer.echo`` and ``typer.secho`` print plain text: :func:`safe` is enough.
"""

from __future__ import annotations

from ..core.printable import printable

__all__ = ["NAME_LIMIT", "PATH_LIMIT", "MESSAGE_LIMIT", "safe", "markup_safe", "console"]

#: characters of a name (a joint, a clip) printed before it is cut short
NAME_LIMIT = 200
#: characters of a path printed before it is cut short (a path is also limited by the system, to about 4096)
PATH_LIMIT = 1000
#: characters of a one-line error or warning message
MESSAGE_LIMIT = 2000


def safe(text, limit: int | None = NAME_LIMIT) -> str:
    """``text`` (a str, a path, bytes or anything with a ``str``) as it can be printed on a terminal.

    Every control character is shown as a visible escape (``\\x1b``, ``\\x07``, ``\\x9b``), a byte of a
    non-UTF-8 file name as ``\\xff``, and text longer than ``limit`` characters (after escaping; None: no
    limit) is cut to ``limit`` and followed by ``… (N characters)``, N being the length of the original text
    (:func:`artrack.core.printable.printable`). The result holds no line break: it stays one line.
    """
    return printable(text, limit)


def markup_safe(text, limit: int | None = NAME_LIMIT) -> str:
    """:func:`safe`, then Rich's markup escaping: for text that goes through Rich (``[blink]`` prints as
    ``[blink]``, ``[/b]`` raises nothing)."""
    from rich.markup import escape

    return escape(safe(text, limit))


def console(stderr: bool = False):
    """A Rich console for artrack's summaries: markup as artrack writes it, but no ``:name:`` emoji codes (a
    clip named ``:fire:.bvh`` prints as that) and no highlighting guessed from the text."""
    from rich.console import Console

    return Console(stderr=stderr, emoji=False, highlight=False)
