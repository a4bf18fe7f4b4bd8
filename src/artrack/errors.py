"""The errors artrack raises on bad input, all under one base class.

Every error the library raises because of what it was given — a malformed
file, an impossible argument, a sweep folder made by other settings —
derives from :class:`ArtrackError`. It is a :class:`ValueError`, so code that
catches ``ValueError`` keeps working, and the command line turns it into its
message and exit code 2 without a traceback. A wrong argument *type* (a list
where a :class:`~artrack.Skeleton` belongs) is a plain :class:`TypeError`
everywhere.

Each message names what is wrong: the file and line (:class:`BVHError`), the
file and frame (:class:`PointCloudError`), the argument or key.
"""

from __future__ import annotations

__all__ = ["ArtrackError", "ArgumentError", "SkeletonError", "BVHError", "PointCloudError", "RunDirError",
           "SweepError", "SweepSettingsError", "ConfigError", "BVHWarning", "LibraryError", "short"]


def short(value, limit: int = 80) -> str:
    """``short(value, limit=80) -> str``: ``repr(value)`` cut to ``limit`` characters with ``'… (N characters)'``.

    For messages that echo a value taken from a file or an argument: a 20 MB joint name or a 3-million-item list
    must not become a 20 MB error line. Strings and bytes say how many characters (bytes) they had; lists, tuples,
    sets and dicts say how many items, and their ``repr`` is built only as far as ``limit`` reaches, never in full
    (containers nested deeper than a few levels show as ``...``, so a 5,000-deep list cannot recurse). Being a
    ``repr``, the result shows control characters escaped (``'\\x1b'``).
    """
    return _short(value, max(int(limit), 8), 0)


def _short(value, limit: int, depth: int) -> str:
    if isinstance(value, (str, bytes, bytearray)):
        if len(value) <= limit:
            return repr(value)
        unit = "characters" if isinstance(value, str) else "bytes"
        return f"{repr(value[:limit])[:limit]}… ({len(value)} {unit})"
    if isinstance(value, (list, tuple, set, frozenset, dict)):
        return "..." if depth >= 4 else _short_container(value, limit, depth + 1)
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text)} characters)"


def _short_container(value, limit: int, depth: int) -> str:
    """The ``repr`` of a container, built item by item only until it passes ``limit``."""
    opening, closing = {list: "[]", tuple: "()"}.get(type(value), "{}")
    if isinstance(value, (set, frozenset)) and not value:
        return f"{type(value).__name__}()"
    items = value.items() if isinstance(value, dict) else value
    parts, length = [], 1
    for item in items:
        piece = (f"{_short(item[0], limit, depth)}: {_short(item[1], limit, depth)}" if isinstance(value, dict)
                 else _short(item, limit, depth))
        parts.append(piece)
        length += len(piece) + 2
        if length > limit:
            text = opening + ", ".join(parts)
            return f"{text[:limit]}… ({len(value)} items)"
    if isinstance(value, tuple) and len(parts) == 1:
        return f"({parts[0]},)"
    return opening + ", ".join(parts) + closing


class ArtrackError(ValueError):
    """Base class of every error artrack raises on bad input."""


class ArgumentError(ArtrackError):
    """An impossible argument value: a wrong shape, a non-finite or out-of-range number, an unknown name."""


class SkeletonError(ArtrackError):
    """A skeleton that cannot be built or used: bad topology, limits, or a joint that cannot be matched."""


class BVHError(ArtrackError):
    """A malformed BVH file; the message names the file and the line."""

    def __init__(self, path, line, message):
        self.path, self.line = str(path), line
        where = f"{path}:{line}" if line is not None else str(path)
        super().__init__(f"{where}: {message}")

    def __reduce__(self):  # picklable across Dask workers despite the three-argument constructor
        return (_rebuild_bvh_error, (self.path, self.line, str(self)))


def _rebuild_bvh_error(path, line, text):
    err = BVHError.__new__(BVHError)
    err.path, err.line = path, line
    ValueError.__init__(err, text)
    return err


class BVHWarning(UserWarning):
    """A BVH file read leniently (frame lines beyond the declared count) or whose unit is a guess; names the file."""


class PointCloudError(ArtrackError):
    """A point-cloud file that cannot be used; the message names the file (and the frame)."""


class RunDirError(ArtrackError):
    """A run folder (``artrack track --out``) that is missing, incomplete or corrupt."""


class SweepError(ArtrackError):
    """A sweep that cannot run as asked, or a sweep folder that cannot be trusted."""


class SweepSettingsError(SweepError):
    """A sweep folder made with other settings or other code than the ones asked for."""


class ConfigError(ArtrackError):
    """A configuration file with an unknown key, a wrong type or an impossible value; names the file and key."""


class LibraryError(ArtrackError):
    """A prior-library file (``artrack learn --out``) that is malformed, of another format version, or made for
    another tracking skeleton's names; the message names the file."""
