"""Names in figures (a clip's, in a title) drawn as text: never as mathtext, never failing to draw.

A clip's name comes from its file name: it may hold a byte that is not UTF-8
(a lone surrogate, which Matplotlib's font code cannot take: the figure, and
with it the run, fails after the tracking), control characters, or two ``$``
(``a$b$.bvh``), which Matplotlib reads as mathtext and may refuse to parse.
:func:`figure_text` gives the name as it is drawn: escapes shown
(:func:`artrack.core.printable.printable`), every ``$`` a literal dollar.
"""

from __future__ import annotations

from ..core.printable import printable

__all__ = ["figure_text", "TITLE_LIMIT"]

#: characters of a name in a figure before it is cut short
TITLE_LIMIT = 120


def figure_text(text, limit: int | None = TITLE_LIMIT) -> str:
    """``text`` (a name, a title) as Matplotlib draws it literally: control characters and non-UTF-8 bytes
    shown as escapes, at most ``limit`` characters (None: no limit), each ``$`` escaped (no mathtext)."""
    return printable(text, limit).replace("$", r"\$")
