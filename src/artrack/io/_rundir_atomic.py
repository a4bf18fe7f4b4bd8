"""A folder written whole or not at all: assembled in a hidden sibling, renamed into place.

:func:`staged_dir` yields an empty staging folder ``.NAME.partial-<pid>-<hex>``
beside the destination ``NAME``; when the block ends without error the staging
folder gets a marker file (:data:`MARKER`, written last) and takes the place
of ``NAME``:

* ``NAME`` absent: one ``rename``;
* ``NAME`` an empty folder or a run folder (:func:`is_run_dir`): on Linux one
  ``renameat2(..., RENAME_EXCHANGE)`` swaps the two folders atomically and the
  old one is deleted from its hidden name; elsewhere the old folder is first
  renamed aside (``.NAME.old-<pid>-<hex>``) — an interruption between the two
  renames leaves the old run under that name, never a half;
* anything else (a file, a folder holding other things): :class:`RunDirError`,
  raised by :func:`check_out_dir` before any work.

The marker is the run's manifest: JSON ``{"artrack": version, "files": [...]}``
listing every file the run wrote. A run folder is replaced only when it holds
nothing but those files (and the marker): a user's ``notes.txt`` beside a
run, or a ``thesis.tex`` beside a stray marker, is refused by name, never
deleted. A marker without a readable list (an empty or older one) lists
:data:`RUN_FILES` and ``config.toml``, what ``artrack track`` writes.

On error or interruption the staging folder is removed. Staging folders left
by a killed process (their pid no longer runs) are removed the next time the
same destination is written.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import re
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path

from .._version import __version__
from ..errors import RunDirError
from ._files import nearest_existing, probe_writable, renamed_error, special_kind
from ._files import process_alive as _alive

__all__ = ["MARKER", "RUN_FILES", "is_run_dir", "run_manifest", "unlisted_files", "check_out_dir", "staged_dir"]

#: the file that makes a folder a run folder (written last)
MARKER = ".artrack-run"
#: what a run folder written before the marker existed may hold
RUN_FILES = frozenset({"metrics.json", "estimate.npz", "estimate.bvh", "error.png"})
#: what a marker without a list of files stands for
_UNLISTED = RUN_FILES | {"config.toml"}
_HIDDEN = re.compile(r"^\.(?P<name>.+)\.(partial|old)-(?P<pid>\d+)-[0-9a-f]+$")


def is_run_dir(d: Path) -> bool:
    """Whether ``d`` is a folder ``artrack track`` wrote (its marker, or only the run files of older versions)."""
    if not d.is_dir() or d.is_symlink():
        return False
    if (d / MARKER).is_file():
        return True
    names = {p.name for p in d.iterdir()}
    return {"metrics.json", "estimate.npz"} <= names and names <= RUN_FILES


def run_manifest(d: Path) -> frozenset:
    """The files the run folder ``d`` lists in its marker (see the module docstring)."""
    d = Path(d)
    try:
        with open(d / MARKER, "rb") as fh:
            data = json.loads(fh.read(1024 * 1024))
        files = data["files"]
        if isinstance(files, list) and all(isinstance(f, str) for f in files):
            return frozenset(files)
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        pass
    return _UNLISTED if (d / MARKER).is_file() else RUN_FILES


def unlisted_files(d: Path) -> list[str]:
    """The entries of run folder ``d`` that its manifest does not list (what replacing it would delete)."""
    listed = run_manifest(d) | {MARKER}
    return sorted(p.name for p in Path(d).iterdir() if p.name not in listed or not (p.is_file() or p.is_symlink()))


def check_out_dir(out) -> Path:
    """Refuse, before any work, an output folder that could not take a run: the reason in a :class:`RunDirError`.

    ``out`` may not exist (it is created), or be an empty folder or a run
    folder (it is replaced). Its parent must be writable: that is tested by
    creating and removing a hidden folder there (``os.access`` says yes to root
    on a read-only mount).
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir() or out.is_symlink():
            what = special_kind(out) or ("a symbolic link" if out.is_symlink() else "a file")
            raise RunDirError(f"{out}: exists and is {what}, not a folder; choose another --out")
        if any(out.iterdir()) and not is_run_dir(out):
            raise RunDirError(f"{out}: exists and is not a run folder of 'artrack track' (it holds "
                              f"{', '.join(sorted(p.name for p in out.iterdir())[:5])}…); choose another --out or "
                              "remove it")
        if any(out.iterdir()):
            foreign = unlisted_files(out)
            if foreign:
                raise RunDirError(f"{out}: holds {', '.join(foreign[:5])}{' …' if len(foreign) > 5 else ''} beside "
                                  f"the run's own files ({MARKER} does not list "
                                  f"{'it' if len(foreign) == 1 else 'them'}); a run folder is replaced whole: move "
                                  f"{'it' if len(foreign) == 1 else 'them'} or choose another --out")
    try:
        probe_writable(out.parent)
    except NotADirectoryError as exc:
        raise RunDirError(f"{out}: {exc}") from None
    except OSError as exc:
        raise RunDirError(f"{out}: cannot write in {nearest_existing(out.parent)} ({exc.strerror or exc})") from None
    return out




def _sweep_leftovers(out: Path) -> None:
    """Remove hidden staging/old folders of ``out`` left by processes that no longer run."""
    try:
        siblings = list(out.parent.iterdir())
    except OSError:
        return
    for p in siblings:
        m = _HIDDEN.match(p.name)
        if m and m["name"] == out.name and int(m["pid"]) != os.getpid() and not _alive(int(m["pid"])):
            shutil.rmtree(p, ignore_errors=True)


_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2``); False where the system cannot."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    AT_FDCWD = -100
    rc = fn(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc != 0:
        err = ctypes.get_errno()
        if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the file system cannot exchange
            return False
        raise OSError(err, os.strerror(err), str(b))
    return True


def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def staged_dir(out):
    """Yield a staging folder that replaces ``out`` whole when the block succeeds (see the module docstring)."""
    out = Path(out)
    check_out_dir(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _sweep_leftovers(out)
    stage = out.parent / f".{out.name}.partial-{os.getpid()}-{secrets.token_hex(4)}"
    stage.mkdir()
    try:
        yield stage
        files = sorted(p.name for p in stage.iterdir())
        (stage / MARKER).write_text(json.dumps({"artrack": __version__, "files": files}) + "\n")
        _fsync_dir(stage)
        check_out_dir(out)  # still replaceable (nothing else took the name meanwhile)
        if not out.exists():
            os.rename(stage, out)
        elif _exchange(stage, out):
            shutil.rmtree(stage, ignore_errors=True)  # the old run, now under the staging name
        else:
            old = out.parent / f".{out.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
            os.rename(out, old)
            os.rename(stage, out)
            shutil.rmtree(old, ignore_errors=True)
        _fsync_dir(out.parent)
    except OSError as exc:  # name the user's folder, never the staging one
        shutil.rmtree(stage, ignore_errors=True)
        raise renamed_error(exc, stage, out) from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
