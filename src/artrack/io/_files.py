"""Atomic file writing: a file either appears whole or not at all.

Every output of artrack (JSON, ``.npz``, BVH, videos, a sweep's run files) is
written to a temporary file beside its destination and moved over it with
``os.replace``, so an interrupted run never leaves a half-written file that a
later run would trust.
"""

from __future__ import annotations

import os
import secrets
import stat
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path, durable: bool = False):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it is removed.

    The temporary name keeps ``path``'s suffix, so writers that choose a format
    by extension (NumPy's ``.npz``, imageio) still do. ``durable`` fsyncs the
    file before the rename (for records a resumed run relies on). An ``OSError``
    (a full disk, a folder that cannot be written) is raised again naming
    ``path``, never the temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:  # the message names the user's path, never the temporary one
        tmp.unlink(missing_ok=True)
        raise renamed_error(exc, tmp, path) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def renamed_error(exc: OSError, tmp: Path, dest: Path) -> OSError:
    """``exc`` with the temporary path ``tmp`` (a file or a staging folder) replaced by ``dest`` wherever it is
    named, so that a message names the user's path."""
    t, d = os.fspath(tmp), os.fspath(dest)

    def sub(name):
        if name is None:
            return None
        name = os.fsdecode(name) if isinstance(name, bytes) else str(name)
        return d + name[len(t):] if name == t or name.startswith(t + os.sep) else name

    if exc.errno is None:  # a library's own message: replace the path where the text has it
        text = str(exc).replace(t, d).replace(Path(t).name, Path(d).name)
        if text == str(exc):
            return exc
        try:
            return type(exc)(text)
        except TypeError:
            return OSError(text)
    names = [sub(exc.filename), sub(exc.filename2)]
    if names == [exc.filename, exc.filename2]:
        return exc  # about another file (an input read inside the block): as it was
    name = names[0] if names[0] is not None else names[1]
    if names[1] == d:  # os.replace(tmp, dest): one path is enough
        name = d
    try:
        return type(exc)(exc.errno, exc.strerror, name)
    except TypeError:
        return OSError(exc.errno, exc.strerror, name)


def write_text_atomic(path, text: str, durable: bool = False) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text, encoding="utf-8")


_KINDS = ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISSOCK, "a socket"))


def special_kind(path) -> str | None:
    """``"a named pipe (FIFO)"``, ``"a character device"``, ... when ``path`` (or what its link points to) is
    a special file; None for a regular file, a folder or nothing. Only ``stat`` is used: nothing is opened."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    for test, name in _KINDS:
        if test(st.st_mode):
            return name
    return None


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine (for stale locks and staging folders)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, as another user's
        return True
    except (OverflowError, ValueError):  # not a pid at all
        return False
    return True


def nearest_existing(path) -> Path:
    """``path`` or its nearest ancestor that exists (absolute)."""
    p = Path(path).absolute()
    while not p.exists():
        p = p.parent
    return p


def probe_writable(folder) -> Path:
    """The nearest existing folder at or above ``folder``, after creating and removing an entry in it.

    A real probe, because ``os.access`` says yes to root on a read-only mount.
    Raises ``NotADirectoryError`` when that ancestor is a file, ``OSError`` when
    nothing can be created in it.
    """
    base = nearest_existing(folder)
    if not base.is_dir():
        raise NotADirectoryError(f"{base} is not a folder")
    probe = base / f".artrack-probe-{os.getpid()}-{secrets.token_hex(4)}"
    probe.mkdir()
    probe.rmdir()
    return base
