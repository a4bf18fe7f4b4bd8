"""Where a command may write: one rule for every ``--out``, checked before any work.

artrack writes only into

* a **new path** (its nearest existing folder must take a new entry: a real probe,
  :func:`artrack.io._files.probe_writable`);
* an **existing regular file that artrack itself wrote** (:func:`written_by_artrack`), which it replaces;
* an **empty folder**, or a **folder artrack made** (its marker and manifest, below), into which it writes
  only the files it lists.

Never into one of the command's inputs (the same file, by device and inode, as the BVH clip, ``--points``,
``--library``, ``--joint-map``, a run folder's files, ...), never into a special file (a device, a FIFO, a
socket, or a symbolic link to one: refused by its ``stat``, never opened), and never over a user's file.
Every refusal is an :class:`~artrack.errors.ArtrackError` that names the path (exit code 2), raised before the
command reads or fits anything.

How artrack recognises its own files: by what they carry, never by their name alone.

* JSON (prior libraries, ``learn --evaluate`` rows, ``samples --json-out``): the first key is ``"format"`` with
  a value starting ``artrack-`` (:data:`FORMATS`).
* HTML (``view --out``): ``<meta name="generator" content="artrack ...">`` in its head.
* Figures written through :func:`figure_metadata`: PNG a ``tEXt`` chunk ``Software = artrack <version>``; PDF
  ``/Creator (artrack ...)`` in its info dictionary (near the end of the file); SVG ``<dc:title>artrack ...``
  in its creator; EPS/PS ``%%Creator: artrack ...``. Other image formats (JPEG, TIFF) carry no such field:
  an existing one is refused.
* Videos (``render``): a GIF's comment extension, an MP4's ``comment`` tag (both ``artrack <version>``).
* Point clouds (``simulate``): an ``.npz`` whose ``meta`` entry has ``"generator": "artrack <version>"``.
* Exports (``export``, :mod:`artrack.io.export`): JSON as above (``"format": "artrack-export"``); C3D its
  ``MANUFACTURER:SOFTWARE`` parameter ``artrack <version>``; RRD its application id ``artrack`` in the
  recording's header. CSV and TRC have no room for a mark that other readers would skip, so they are
  recognised by their exact header: the CSV by its first line, exactly ``frame,time_s`` then
  ``<joint>_x,<joint>_y,<joint>_z`` per joint (:func:`artrack.io.export.tables.csv_header`); the TRC by its
  first line ``PathFileType 4 (X/Y/Z) <name> artrack <version>`` (tab-separated) followed by OpenSim's key
  line. A user's CSV with exactly that header would be taken for artrack's (and replaced); any other CSV is
  refused. BVH has no room for a mark: an existing ``.bvh`` is refused.

Files written before these marks existed are not recognised: such a file is refused like a user's (the
message says to remove it or choose another path).

Folders artrack made. A track run folder carries ``.artrack-run``
(:mod:`artrack.io._rundir_atomic`); sweeps, studies and the demo's folder carry :data:`FOLDER_MARKER`, JSON
``{"artrack": version, "kind": "sweep" | "study" | "demo", "files": [...]}``: the paths (relative, ``/``)
the folder's command writes there, a trailing ``/`` for a subfolder that is wholly artrack's. The marker is
written *before* the files it lists, so an interrupted command leaves no file of its own unlisted.
:func:`check_folder` refuses a folder that is neither new, empty, marked with the same kind nor recognised
as an older folder of that kind, and one where a path the command will write holds a file the manifest
does not list. Nothing artrack did not list is ever overwritten or deleted.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from .._version import __version__
from ..errors import ArgumentError
from ._files import nearest_existing, probe_writable, special_kind
from ._reading import peek_json

__all__ = ["TAG", "FORMATS", "FOLDER_MARKER", "special_kind", "written_by_artrack", "figure_metadata",
           "check_output_file", "check_not_input", "check_distinct", "check_folder", "folder_manifest",
           "claim_folder", "inputs_of"]

#: what artrack writes into every file that has room for it
TAG = f"artrack {__version__}"
#: the ``"format"`` values of artrack's JSON outputs (the prior libraries name theirs in priors.library)
FORMATS = {"study_rows": "artrack-study-rows", "sample_spread": "artrack-sample-spread", "export": "artrack-export"}
#: the marker (and manifest) of a sweep's, a study's or the demo's folder
FOLDER_MARKER = ".artrack-folder"

_HEAD = 64 * 1024
_TAIL = 1024 * 1024


# --------------------------------------------------------------------------- what a path is
def _describe(path: Path) -> str:
    """``path``, with the target of a symbolic link (``a -> b``)."""
    if path.is_symlink():
        try:
            return f"{path} -> {os.readlink(path)}"
        except OSError:
            pass
    return str(path)


def inputs_of(**named) -> list[tuple[str, Path]]:
    """``[(label, path)]`` of the given inputs, None left out: ``inputs_of(**{"--library": lib})``."""
    return [(label, Path(os.fspath(p))) for label, p in named.items() if p is not None]


# --------------------------------------------------------------------------- recognising artrack's files
def _head_tail(path: Path) -> tuple[bytes, bytes]:
    with open(path, "rb") as fh:
        head = fh.read(_HEAD)
        size = os.fstat(fh.fileno()).st_size
        if size <= _HEAD:
            return head, b""
        fh.seek(max(size - _TAIL, _HEAD))
        return head, fh.read(_TAIL)


_TAG_RE = rb"artrack [0-9]"
#: what marks a file as artrack's (searched in its first 64 KiB, and for PDF and MP4 in its last 1 MiB)
_MARKS = (
    (False, rb'\A\s*\{\s*"format"\s*:\s*"artrack-'),                                   # JSON
    (False, rb'\A\s*(<!DOCTYPE html>\s*)?<html[\s\S]*?<meta\s+name="generator"\s+content="artrack[ "]'),  # HTML
    (False, rb"\A\x89PNG\r\n\x1a\n[\s\S]*?tEXtSoftware\x00" + _TAG_RE),                 # PNG
    (True, rb"\A%PDF-[\s\S]*/Creator\s*\(" + _TAG_RE),                                    # PDF (info at the end)
    (False, rb"\A\s*<\?xml[\s\S]*?<svg[\s\S]*?<dc:creator>\s*<cc:Agent>\s*<dc:title>" + _TAG_RE),  # SVG
    (False, rb"\A%!PS[\s\S]*?%%Creator: " + _TAG_RE),                                      # EPS, PS
    (False, rb"\AGIF8[79]a[\s\S]*?\x21\xfe[\s\S]" + _TAG_RE),                              # GIF comment
    (True, rb"\A[\s\S]{4}ftyp[\s\S]*\xa9cmt[\s\S]{0,40}" + _TAG_RE),                       # MP4 comment tag
    (False, rb"\Aframe,time_s(?:,[^,\r\n]+_x,[^,\r\n]+_y,[^,\r\n]+_z)+\r?\n"),                # CSV export
    (False, rb"\APathFileType\t4\t\(X/Y/Z\)\t[^\t\r\n]*\t" + _TAG_RE + rb"[^\r\n]*\r?\nDataRate\tCameraRate\t"),  # TRC
    (False, rb"\A[\s\S]P[\s\S]*?SOFTWARE[\s\S]{3,8}" + _TAG_RE),                                # C3D parameter
    (False, rb"\ARRF2[\s\S]{0,160}?\n\x07artrack"),                                          # RRD application id
)


def _npz_by_artrack(path: Path) -> bool:
    import zipfile

    import numpy as np

    try:
        with zipfile.ZipFile(path) as zf:
            info = zf.getinfo("meta.npy")
            if info.file_size > _HEAD:
                return False
            with zf.open(info) as fh:
                meta = json.loads(str(np.load(fh, allow_pickle=False)))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, RecursionError, EOFError):
        return False
    return isinstance(meta, dict) and str(meta.get("generator", "")).startswith("artrack ")


def written_by_artrack(path) -> bool:
    """Whether the regular file ``path`` carries artrack's mark (see the module docstring), whatever its name;
    False for anything else. Reads at most its first 64 KiB and last 1 MiB (and an ``.npz``'s ``meta``)."""
    path = Path(path)
    if special_kind(path) or not path.is_file():
        return False
    try:
        head, end = _head_tail(path)
    except OSError:
        return False
    if head.startswith(b"PK\x03\x04"):
        return _npz_by_artrack(path)
    whole = head + end  # the PDF's and MP4's marks: the file's start, its end
    return any(re.search(p, whole if both else head) for both, p in _MARKS)


def figure_metadata(path) -> dict | None:
    """The ``metadata=`` for matplotlib's ``savefig`` that marks a figure at ``path`` as artrack's (None for a
    format without such a field)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".png":
        return {"Software": TAG}
    if suffix in (".pdf", ".svg", ".eps", ".ps"):
        return {"Creator": TAG}
    return None


# --------------------------------------------------------------------------- files
def _same(a: Path, b: Path) -> bool:
    try:
        sa, sb = os.stat(a), os.stat(b)
    except (OSError, ValueError):
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _files_of(folder: Path, limit: int = 10_000) -> list[Path]:
    """The regular files directly in ``folder`` (a run folder given as input), at most ``limit``."""
    out = []
    try:
        for i, p in enumerate(os.scandir(folder)):
            if i >= limit:
                break
            if p.is_file():
                out.append(Path(p.path))
    except OSError:
        pass
    return out


def check_not_input(out, inputs, option: str = "--out", error=ArgumentError) -> None:
    """Refuse ``out`` when it is the same file as one of ``inputs`` (``[(label, path)]``), or as a file directly
    in an input folder (a run folder's ``estimate.npz``)."""
    out = Path(out)
    if not out.exists():
        return
    for label, inp in inputs:
        inp = Path(inp)
        candidates = [inp] + (_files_of(inp) if inp.is_dir() and not out.is_dir() else [])
        for c in candidates:
            if _same(out, c):
                what = f"{label} {inp}" if c == inp else f"{c}, a file of {label} {inp}"
                raise error(f"{option} {out} is {what}: artrack never writes over its input; choose another "
                            f"{option}")


def check_distinct(outputs) -> None:
    """Refuse two outputs of one command at the same path (``[(option, path)]``, None left out)."""
    seen = {}
    for option, p in outputs:
        if p is None:
            continue
        key = os.path.abspath(os.fspath(p))
        if key in seen:
            raise ArgumentError(f"{seen[key]} and {option} are the same file {p}: give each its own path")
        seen[key] = option


def check_output_file(out, inputs=(), option: str = "--out", error=ArgumentError) -> Path:
    """The rule for a file output (see the module docstring); returns ``out`` as a Path.

    Refused, before anything is opened: a special file (or a link to one), a folder, one of ``inputs``,
    an existing file artrack did not write, and a path whose folder cannot take a new file.
    """
    out = Path(out)
    kind = special_kind(out)
    if kind is not None:
        raise error(f"{option} {_describe(out)} is {kind}, not a regular file: artrack writes only regular "
                    f"files; choose another {option}")
    if out.is_dir():
        raise error(f"{option} {out} is a folder; give a file name")
    check_not_input(out, inputs, option, error)
    if out.exists() and not written_by_artrack(out):
        raise error(f"{_describe(out)} exists and was not written by artrack; choose another {option} or "
                    "remove it")
    try:
        probe_writable(out.parent)
    except NotADirectoryError as exc:
        raise error(f"{option} {out}: {exc}") from None
    except OSError as exc:
        raise error(f"{option} {out}: cannot write in {nearest_existing(out.parent)} "
                    f"({exc.strerror or exc})") from None
    return out


# --------------------------------------------------------------------------- folders
def folder_manifest(folder, kind: str | None = None) -> tuple[str | None, set[str]] | None:
    """``(kind, listed paths)`` of ``folder``'s :data:`FOLDER_MARKER`, or None when it has none readable
    (or, with ``kind``, one of another kind: then ``(its kind, set())``)."""
    data = peek_json(Path(folder) / FOLDER_MARKER, 4 * 1024 * 1024)
    if not isinstance(data, dict) or not isinstance(data.get("files"), list):
        return None
    found = data.get("kind") if isinstance(data.get("kind"), str) else None
    if kind is not None and found != kind:
        return found, set()
    return found, {f for f in data["files"] if isinstance(f, str)}


def _listed(rel: str, listed: set[str]) -> bool:
    if rel in listed:
        return True
    parts = rel.split("/")
    return any("/".join(parts[:i]) + "/" in listed for i in range(1, len(parts)))


def _names(folder: Path, n: int = 5) -> str:
    names = sorted(p.name for p in folder.iterdir())
    return ", ".join(names[:n]) + (" …" if len(names) > n else "")


def check_folder(out, kind: str, writes, *, legacy=None, inputs=(), option: str = "--out",
                 error=ArgumentError) -> set[str]:
    """The rule for an output folder of ``kind`` (see the module docstring); returns the paths its manifest
    lists (every path of ``writes`` for an older folder of that kind, none for a new or empty one).

    ``writes``: the relative paths (``/``) the command will write there; a trailing ``/`` names a subfolder
    (checked by the caller). ``legacy(folder)``: whether an unmarked folder is one of ``kind`` made before
    the marker. ``inputs`` (``[(label, path)]``): an input at one of ``writes`` is refused.
    """
    from ._rundir_atomic import is_run_dir

    out = Path(out)
    kind_of = special_kind(out)
    if (out.is_symlink() and not out.exists()) or (out.exists() and not out.is_dir()):  # a link to a folder: ok
        what = kind_of or ("a broken symbolic link" if not out.exists() else "a file")
        raise error(f"{option} {_describe(out)} exists and is {what}, not a folder; choose another {option}")
    listed: set[str] = set()
    if out.is_dir():
        try:
            empty = not any(out.iterdir())
        except OSError as exc:
            raise error(f"{option} {out}: cannot read the folder ({exc.strerror or exc})") from None
        if not empty:
            mark = folder_manifest(out, kind)
            if mark is not None and mark[0] != kind:
                raise error(f"{option} {out} is the folder of an artrack {mark[0] or 'command'}, not of a {kind}; "
                            f"choose another {option}")
            if mark is not None:
                listed = mark[1]
            elif is_run_dir(out):
                raise error(f"{option} {out} is a run folder of 'artrack track', not a {kind} folder; choose "
                            f"another {option}")
            elif legacy is not None and legacy(out):
                listed = set(writes)
            else:
                raise error(f"{option} {out} is a folder artrack did not make (it holds {_names(out)}); choose "
                            f"another {option}, an empty folder, or remove it")
            foreign = []
            for rel in writes:
                p = out / rel
                if rel.endswith("/") or not (p.exists() or p.is_symlink()):
                    continue
                if not _listed(rel, listed) or not p.is_file() or p.is_symlink() or special_kind(p):
                    foreign.append(rel)
            if foreign:
                raise error(f"{option} {out} holds {', '.join(foreign[:5])}{' …' if len(foreign) > 5 else ''}, "
                            f"which artrack did not write there and would overwrite; move "
                            f"{'it' if len(foreign) == 1 else 'them'} or choose another {option}")
    for label, inp in inputs:
        for rel in writes:
            target = out / rel.rstrip("/")
            if _same(target, inp) or (rel.endswith("/") and _inside(inp, target)):
                raise error(f"{option} {out} would write over {label} {inp}: artrack never writes over its input; "
                            f"choose another {option}")
    try:
        probe_writable(out if out.is_dir() else out.parent)
    except NotADirectoryError as exc:
        raise error(f"{option} {out}: {exc}") from None
    except OSError as exc:
        raise error(f"{option} {out}: cannot write in {nearest_existing(out)} ({exc.strerror or exc})") from None
    return listed


def _inside(path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
    except ValueError:
        return False
    return True


def claim_folder(out, kind: str, writes) -> None:
    """Record in ``out``'s :data:`FOLDER_MARKER` that it is a ``kind`` folder whose files include ``writes``
    (added to what it listed); call it after :func:`check_folder` and before writing them."""
    from ._files import write_text_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mark = folder_manifest(out, kind)
    listed = mark[1] if mark is not None and mark[0] == kind else set()
    files = sorted(listed | set(writes))
    write_text_atomic(out / FOLDER_MARKER, json.dumps({"artrack": __version__, "kind": kind, "files": files},
                                                      indent=1) + "\n")
