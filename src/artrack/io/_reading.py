"""Reading a user's input file: regular files only, never blocking, never more than a cap, never too deep.

Every reader of a file a user names (``--config``, ``--joint-map``,
``--library``, ``learn --rows``, a BVH clip, ``--points``, a run folder) goes
through here, because ``open(path).read()`` trusts the path: ``/dev/zero``
grows memory at a gigabyte a second, a named pipe or ``/dev/urandom`` blocks
for ever, and a JSON or TOML text nested 5,000 deep makes the parser raise a
``RecursionError``. The rules:

* :func:`check_regular_file`: the path must be a regular file (symbolic links
  followed); a folder, a device, a named pipe (FIFO) or a socket is refused,
  naming the file and what it is. Readers that hand a path to a library
  (``.npz`` members, depth PNGs) call it before opening.
* :func:`read_input_bytes`: :func:`check_regular_file`, then ``os.open`` with
  ``O_NONBLOCK | O_NOCTTY`` (a FIFO swapped in after the check does not block
  the open), ``fstat`` of the descriptor (the file actually opened must be
  regular too), then at most ``cap + 1`` bytes read: a file over its kind's
  cap is refused with its size and the cap. :func:`read_input_text` decodes
  UTF-8 and names the file when it cannot.
* :func:`check_nesting`: the bracket depth of a TOML or JSON text, outside
  strings and comments, at most :data:`MAX_NESTING`; :func:`parse_json` and
  :func:`parse_toml` scan first (a clear message) and catch ``RecursionError``
  as a backstop.
* :func:`parse_json` refuses an integer of more than :data:`MAX_INT_DIGITS`
  digits without converting it (Python's own limit is a ``ValueError`` that
  names nothing); ``keep_huge=True`` returns a :class:`HugeInt` marker instead,
  for a validator that names the key.
* :func:`shorten`: a value as echoed in an error, at most about 60
  characters, with its length, so a 3-million-item list never makes a 24 MB
  message.

OS errors (a missing file, no permission) propagate as ``OSError``: each reader
words them its own way. Every other failure is ``error(f"{path}: ...")``.
"""

from __future__ import annotations

import json
import os
import re
import stat
import tomllib

from ..errors import ArtrackError, BVHError, short

__all__ = ["read_input_bytes", "peek_json", "read_input_text", "check_regular_file", "check_nesting", "parse_json",
           "parse_toml", "shorten", "HugeInt", "KINDS", "MAX_NESTING", "MAX_INT_DIGITS",
           "CONFIG_MAX_BYTES", "JOINT_MAP_MAX_BYTES", "LIBRARY_MAX_BYTES", "ROWS_MAX_BYTES", "BVH_MAX_BYTES",
           "METRICS_MAX_BYTES", "POINTS_MAX_BYTES", "INTRINSICS_MAX_BYTES"]

_MiB = 1024 ** 2
#: a config file is a flat table of options, a few hundred bytes; a megabyte is thousands of options
CONFIG_MAX_BYTES = 1 * _MiB
#: a joint map names fifteen model points, well under a kilobyte
JOINT_MAP_MAX_BYTES = 1 * _MiB
#: the bundled mixture of every shared clip is 0.3 MB; a library of a thousand recordings stays under 64 MB
LIBRARY_MAX_BYTES = 64 * _MiB
#: ``learn --evaluate`` rows: about a kilobyte a run, so 256 MB is a quarter of a million runs
ROWS_MAX_BYTES = 256 * _MiB
#: a BVH clip: the shared clips are 0.1-10 MB; an hour of 120 Hz capture of 60 joints is about 0.5 GB
BVH_MAX_BYTES = 1024 * _MiB
#: a run's ``metrics.json``: per-frame curves of a long run are a few MB
METRICS_MAX_BYTES = 64 * _MiB
#: one point-cloud frame (``.ply``): a million points is 12 MB binary, about 40 MB as text
POINTS_MAX_BYTES = 1024 * _MiB
#: a depth camera's ``intrinsics.json``: a dozen numbers
INTRINSICS_MAX_BYTES = 1 * _MiB

#: ``{kind: (what it is called in messages, the cap in bytes)}``
KINDS = {
    "config": ("config file", CONFIG_MAX_BYTES),
    "joint map": ("joint map", JOINT_MAP_MAX_BYTES),
    "library": ("prior library", LIBRARY_MAX_BYTES),
    "rows": ("study rows file", ROWS_MAX_BYTES),
    "bvh": ("BVH clip", BVH_MAX_BYTES),
    "metrics": ("run's metrics.json", METRICS_MAX_BYTES),
    "estimate": ("run's estimate.npz", None),
    "points": ("point-cloud file", POINTS_MAX_BYTES),
    "intrinsics": ("intrinsics.json", INTRINSICS_MAX_BYTES),
}
#: the deepest bracket nesting a TOML or JSON input may have (artrack's own files nest 5 deep)
MAX_NESTING = 64
#: the longest integer (digits) a JSON input may hold; artrack writes none over 20
MAX_INT_DIGITS = 100


def _fail(error, path, message: str):
    if isinstance(error, type) and issubclass(error, BVHError):
        return error(path, None, message)
    return error(f"{path}: {message}")


def _noun(kind: str) -> str:
    return KINDS.get(kind, (kind, None))[0]


def _what(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _size(n: int) -> str:
    for unit, f in (("GiB", 1024 ** 3), ("MiB", _MiB), ("KiB", 1024)):
        if n >= f:
            return f"{n / f:.1f} {unit}"
    return f"{n} bytes"


def check_regular_file(path, kind: str, error=ArtrackError) -> os.stat_result:
    """The ``os.stat`` of ``path`` if it is a regular file; ``error`` naming it and what it is otherwise.

    A missing or unreadable path raises the ``OSError`` of ``os.stat``.
    """
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise _fail(error, path, f"is {_what(st.st_mode)}, not a regular file; a {_noun(kind)} must be a "
                                 "regular file") from None
    return st


def _too_big(error, path, kind, size, cap, at_least=False):
    name = next((n for n, v in globals().items() if n.endswith("_MAX_BYTES") and v == cap), None)
    size_text = "holds more than" if at_least else f"{size} bytes is more than"
    const = f", artrack.io._reading.{name}" if name else ""
    cap_text = f"{_size(cap)} ({cap} bytes{const})" if cap >= 1024 else f"{_size(cap)}{const and f' ({const[2:]})'}"
    return _fail(error, path, f"{size_text} the {cap_text} a {_noun(kind)} may have; is it the right file?")


def read_input_bytes(path, kind: str, limit: int | None = None, error=ArtrackError) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` (default: the cap of ``kind``, :data:`KINDS`).

    Never blocks (``O_NONBLOCK``) and never reads more than ``limit + 1`` bytes; refuses a folder, a
    device, a FIFO or a socket (checked before and after opening) and a file over the cap, each as
    ``error`` naming the file. ``OSError`` of a missing or unreadable file propagates.
    """
    cap = KINDS.get(kind, (kind, None))[1] if limit is None else int(limit)
    st = check_regular_file(path, kind, error)
    if cap is not None and st.st_size > cap:
        raise _too_big(error, path, kind, st.st_size, cap)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # swapped between the stat and the open
            raise _fail(error, path, f"is {_what(st.st_mode)}, not a regular file; a {_noun(kind)} must be a "
                                     "regular file")
        chunks, have = [], 0
        want = None if cap is None else cap + 1
        while want is None or have < want:
            chunk = os.read(fd, 1 << 24 if want is None else min(1 << 24, want - have))
            if not chunk:
                break
            chunks.append(chunk)
            have += len(chunk)
    finally:
        os.close(fd)
    if cap is not None and have > cap:  # grew after the stat, or a file that reports no size
        raise _too_big(error, path, kind, have, cap, at_least=True)
    return b"".join(chunks)


def peek_json(path, limit: int):
    """The JSON value in ``path`` (a marker, a manifest: artrack's own small files), or None for anything
    that is not a regular file of at most ``limit`` bytes holding valid JSON: for asking "is this artrack's?",
    where an unreadable answer means no."""
    try:
        return parse_json(read_input_bytes(path, "JSON file", limit).decode("utf-8"), path)
    except (OSError, ValueError, ArtrackError):
        return None


def read_input_text(path, kind: str, limit: int | None = None, error=ArtrackError, encoding: str = "utf-8") -> str:
    """:func:`read_input_bytes` decoded as UTF-8; ``error`` naming the file and the first bad byte otherwise."""
    raw = read_input_bytes(path, kind, limit, error)
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        bad = raw[exc.start:exc.start + 1]
        raise _fail(error, path, f"not UTF-8 text (byte 0x{bad.hex()} on line {line}, offset {exc.start}); a "
                                 f"{_noun(kind)} is UTF-8 text") from None


# strings as "unrolled loops" (a run of plain characters, then an escape and another run): linear, no
# backtracking per character, so a 20 MB string scans in milliseconds
_JSON_TOKENS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?|[\[\]{}]', re.S)
_TOML_TOKENS = re.compile(r'"""[\s\S]*?(?:"""|\Z)|\'\'\'[\s\S]*?(?:\'\'\'|\Z)|"[^"\\\n]*(?:\\.[^"\\\n]*)*"?'
                          r'|\'[^\'\n]*\'?|#[^\n]*|[\[\]{}]', re.S)


def check_nesting(text: str, path, limit: int = MAX_NESTING, error=ArtrackError, syntax: str = "json") -> None:
    """``error`` naming ``path`` and the line when ``text`` nests brackets (``[``, ``{``) deeper than ``limit``.

    Brackets inside strings (and TOML comments) do not count; ``syntax`` is "json" or "toml".
    """
    depth = 0
    tokens = _TOML_TOKENS if syntax == "toml" else _JSON_TOKENS
    for m in tokens.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            if depth > limit:
                line = text.count("\n", 0, m.start()) + 1
                raise _fail(error, path, f"nested more than {limit} deep (line {line}); no "
                                         f"{syntax.upper()} file artrack reads nests so deep")
        elif c in "]}":
            depth = max(depth - 1, 0)


class HugeInt:
    """An integer of more than :data:`MAX_INT_DIGITS` digits, kept as its text length only (never converted)."""

    __slots__ = ("digits",)

    def __init__(self, text: str):
        self.digits = len(text.lstrip("-"))

    def __repr__(self) -> str:
        return f"<an integer of {self.digits} digits>"


def parse_json(text: str, path, error=ArtrackError, *, keep_huge: bool = False, limit: int = MAX_NESTING):
    """The JSON value of ``text`` (read from ``path``), nesting and integer length checked first.

    ``error(f"{path}: not valid JSON (...)")`` for malformed text; an integer longer than
    :data:`MAX_INT_DIGITS` is refused naming the file, or with ``keep_huge`` becomes a :class:`HugeInt`.
    """
    check_nesting(text, path, limit, error, "json")

    def parse_int(s: str):
        if len(s) > MAX_INT_DIGITS:
            if keep_huge:
                return HugeInt(s)
            raise _fail(error, path, f"holds an integer of {len(s.lstrip('-'))} digits (more than "
                                     f"{MAX_INT_DIGITS}); no artrack file holds such a number")
        return int(s)

    try:
        return json.loads(text, parse_int=parse_int)
    except json.JSONDecodeError as exc:
        raise _fail(error, path, f"not valid JSON ({exc.msg}, line {exc.lineno} column {exc.colno})") from None
    except RecursionError:
        raise _fail(error, path, "not valid JSON (nested too deep)") from None


def parse_toml(text: str, path, error=ArtrackError, *, message: str = "not a valid TOML file",
               limit: int = MAX_NESTING) -> dict:
    """The TOML table of ``text`` (read from ``path``), its nesting checked first.

    ``error(f"{path}: {message} (...)")`` for malformed text.
    """
    check_nesting(text, path, limit, error, "toml")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _fail(error, path, f"{message} ({exc})") from None
    except RecursionError:
        raise _fail(error, path, f"{message} (nested too deep)") from None
    except ValueError:  # an integer beyond Python's digit limit (sys.get_int_max_str_digits)
        raise _fail(error, path, f"{message} (it holds an integer too long to convert; no artrack file holds "
                                 "such a number)") from None


def shorten(value, width: int = 60) -> str:
    """``repr(value)`` as echoed in an error, at most about ``width`` characters (:func:`artrack.errors.short`)."""
    return short(value, width)
