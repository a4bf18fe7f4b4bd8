"""Text from outside (a joint name, a file name) with every character that could act shown as an escape.

A name read from a file, or a path the user typed, may carry what a terminal
or a renderer obeys rather than shows: ``ESC ] 0 ; ... BEL`` retitles a
terminal, ``ESC [ 2 J`` clears it, a right-to-left override reorders the line,
a byte of a file name that is not UTF-8 (decoded by Python to a lone
surrogate) cannot be written by any encoder at all. :func:`printable` turns
each into visible text (``\\x1b``, ``\\u202e``, ``\\xff``) and cuts long text
short, looking only at the part it keeps. The command line's
:mod:`artrack.cli._text` and the figures' titles build on it.
"""

from __future__ import annotations

import os
import re

__all__ = ["printable"]

# C0 (with ESC, BEL, CR, LF, TAB), DEL and C1; the surrogates (a file name's bytes that are not UTF-8, or a lone
# surrogate that no terminal encoding can write); line and paragraph separators; and the invisible format
# characters that reorder or hide text (soft hyphen, zero-width, bidirectional overrides, the BOM, tags)
_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\xad\u061c\u180e\u200b-\u200f\u2028-\u202e\u2060-\u206f\ufeff"
                     "\ufff9-\ufffb\ud800-\udfff\U000e0000-\U000e007f]")
_ESCAPE_AT_END = re.compile(r"\\(x[0-9a-f]{0,1}|u[0-9a-f]{0,3}|U[0-9a-f]{0,7})\Z")


def _escape(match: re.Match) -> str:
    code = ord(match.group())
    if 0xDC80 <= code <= 0xDCFF:  # os.fsdecode's surrogateescape: the byte the file name had
        return f"\\x{code - 0xDC00:02x}"
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"


def as_text(value) -> str:
    """A str, a path, bytes (a file name: decoded as the file system does) or anything else's ``str``."""
    if isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if isinstance(value, (bytes, bytearray)):
        return os.fsdecode(bytes(value))
    return value if isinstance(value, str) else str(value)


def printable(value, limit: int | None = None) -> str:
    """``value`` as text with every control or invisible character shown as an escape, at most ``limit`` long.

    Control characters (C0 with ESC, BEL, CR and LF; DEL; C1) show as ``\\x1b``, a non-UTF-8 file name's byte
    as ``\\xff``, invisible format characters as ``\\u202e``: the result holds no line break and nothing a
    terminal obeys. Text longer than ``limit`` characters (after escaping; None: no limit) is cut to ``limit``,
    never inside an escape, and followed by ``… (N characters)``, N being the original length. Only the first
    ``limit`` characters are looked at, so a 20 MB name costs no more than a short one.
    """
    text = as_text(value)
    if limit is None:
        return _UNSAFE.sub(_escape, text)
    limit = max(int(limit), 1)
    shown = _UNSAFE.sub(_escape, text[:limit])
    if len(text) <= limit and len(shown) <= limit:
        return shown
    if len(shown) > limit:
        shown = _ESCAPE_AT_END.sub("", shown[:limit])  # a cut "\x1" would read as another character
    return f"{shown}… ({len(text)} characters)"
