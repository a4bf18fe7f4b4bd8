"""Atomic file writing: a file either appears whole or not at all.

Every output of artrack (JSON, ``.npz``, BVH, videos, a sweep's run files) is
written to a temporary file beside its destination and moved over it with
``os.replace``, so an interrupted run never leaves a half-written file that a
later run would trust.
"""

from __future__ import annotations

import os
import secrets
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path, durable: bool = False):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it is removed.

    The temporary name keeps ``path``'s suffix, so writers that choose a format
    by extension (NumPy's ``.npz``, imageio) still do. ``durable`` fsyncs the
    file before the rename (for records a resumed run relies on).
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
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path, text: str, durable: bool = False) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text)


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
