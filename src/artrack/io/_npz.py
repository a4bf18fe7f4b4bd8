"""Reading ``.npz`` files that may be hostile: every member checked before a byte of it is allocated.

``numpy.load`` trusts what a file declares: a 543-byte ``.npz`` whose member
header claims shape (10¹², 3) makes it allocate 21.8 TiB, a truncated zip
raises ``zipfile.BadZipFile`` (not a ``ValueError``), and a member that is not
a ``.npy`` comes back as raw ``bytes``. :func:`read_npz` reads the zip's
directory itself and, for every member, before loading it:

* the member's name must end in ``.npy`` and its content start with the
  ``.npy`` magic (format 1.0, 2.0 or 3.0);
* the header's dtype must hold no Python objects (``allow_pickle`` stays
  False: a crafted pickle is refused, not run);
* the header's ``shape × itemsize`` plus the header must equal the member's
  uncompressed size in the zip directory, and that size may not exceed what
  DEFLATE can expand its compressed size to (1032:1) — so a declared size
  larger than the file is an error, never an allocation;
* a CRC or decompression error on reading is an error too.

Every failure is ``error_cls(f"{path}: ...")`` naming the file and the member.
"""

from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path

import numpy as np
from numpy.lib import format as npformat

from ..errors import ArtrackError, PointCloudError, RunDirError
from ._memory import available_memory
from ._reading import check_regular_file

__all__ = ["read_npz", "read_npy", "MAX_DEFLATE_RATIO"]

#: DEFLATE's largest possible expansion (258 bytes from one 2-bit code): a
#: member declaring more than this many bytes per compressed byte is corrupt.
MAX_DEFLATE_RATIO = 1032

_READ_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, ValueError, KeyError,
                NotImplementedError, RuntimeError, UnicodeDecodeError, OverflowError, SyntaxError, TypeError)


def _open_regular(path, error_cls):
    """``path`` open for reading if it is a regular file (checked before and after opening, never blocking)."""
    check_regular_file(path, "estimate" if error_cls is RunDirError else "points", error_cls)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise error_cls(f"{path}: is not a regular file")
    return os.fdopen(fd, "rb")


def _header(fh, where: str, error_cls):
    """(shape, fortran_order, dtype, header length) of the ``.npy`` open in ``fh``."""
    try:
        version = npformat.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = npformat.read_array_header_1_0(fh, max_header_size=10000)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = npformat.read_array_header_2_0(fh, max_header_size=10000)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
    except _READ_ERRORS as exc:
        raise error_cls(f"{where}: not a NumPy array ({exc})") from None
    return shape, fortran, dtype, fh.tell()


def read_npz(path, error_cls: type[ArtrackError] = PointCloudError, max_bytes: int | None = None) -> dict:
    """The arrays of the ``.npz`` at ``path``, each checked before it is read (see the module docstring).

    Parameters
    ----------
    path : the file
    error_cls : the :class:`~artrack.errors.ArtrackError` subclass to raise
    max_bytes : refuse a file whose arrays would take more than this many bytes in all (default: the
        memory this process can still take, :func:`artrack.io._memory.available_memory`)

    Returns
    -------
    dict mapping each member's name (without ``.npy``) to its array.
    """
    path = Path(path)
    if max_bytes is None:
        max_bytes = available_memory()
    try:  # a regular file only, opened without blocking (a FIFO swapped in after the check is refused too)
        raw = _open_regular(path, error_cls)
    except FileNotFoundError:
        raise error_cls(f"{path}: no such file") from None
    except OSError as exc:
        raise error_cls(f"{path}: cannot read ({exc.strerror or exc})") from None
    with raw:  # ZipFile does not close a file object it was given
        return _read_members(_zipfile_of(raw, path, error_cls), path, error_cls, max_bytes)


def _zipfile_of(fh, path, error_cls) -> zipfile.ZipFile:
    """The zip directory of the open file ``fh``; ``error_cls`` naming ``path`` when it is not a zip."""
    try:
        return zipfile.ZipFile(fh)
    except _READ_ERRORS as exc:
        raise error_cls(f"{path}: not a readable .npz (truncated or corrupt zip: {exc})") from None


def _read_members(zf: zipfile.ZipFile, path, error_cls, max_bytes) -> dict:
    out = {}
    total = 0
    with zf:
        infos = zf.infolist()
        for info in infos:
            name = info.filename
            where = f"{path}: member {name!r}"
            if not name.endswith(".npy"):
                raise error_cls(f"{where} is not a NumPy array (.npy)")
            key = name[:-4]
            if key in out:
                raise error_cls(f"{where} appears twice")
            if info.compress_type == zipfile.ZIP_STORED:
                limit = info.compress_size
            else:
                limit = info.compress_size * MAX_DEFLATE_RATIO
            if info.file_size > limit:
                raise error_cls(f"{where} declares {info.file_size} bytes, more than its {info.compress_size} "
                                "compressed bytes can hold (corrupt file)")
            try:
                with zf.open(info) as fh:
                    shape, fortran, dtype, hlen = _header(fh, where, error_cls)
                    if dtype.hasobject:
                        raise error_cls(f"{where} holds Python objects (dtype {dtype}); artrack never unpickles")
                    if any(not isinstance(s, int) or s < 0 for s in shape):
                        raise error_cls(f"{where}: bad shape {shape}")
                    n = int(np.prod(shape, dtype=object)) if shape else 1
                    nbytes = n * dtype.itemsize
                    if nbytes + hlen != info.file_size:
                        raise error_cls(f"{where}: its header declares shape {shape} of {dtype} ({nbytes} bytes) "
                                        f"but the member holds {info.file_size - hlen} bytes (corrupt or "
                                        "truncated file)")
                    total += nbytes
                    if max_bytes is not None and total > max_bytes:
                        raise error_cls(f"{path}: its arrays declare {total} bytes, more than the {max_bytes} "
                                        "bytes of memory available")
                    data = fh.read(nbytes)
                    if len(data) != nbytes:
                        raise error_cls(f"{where} is truncated ({len(data)} of {nbytes} bytes)")
            except ArtrackError:
                raise
            except _READ_ERRORS as exc:
                raise error_cls(f"{where}: cannot be read (corrupt file: {type(exc).__name__}: {exc})") from None
            arr = np.frombuffer(data, dtype=dtype) if nbytes else np.empty(0, dtype=dtype)
            arr = arr.reshape(shape, order="F" if fortran else "C")
            out[key] = arr.copy() if arr.size else arr  # writable, owns its memory
    return out


def read_npy(path, error_cls: type[ArtrackError] = PointCloudError) -> np.ndarray:
    """The array of the ``.npy`` at ``path``, its header checked against the file's size before reading."""
    path = Path(path)
    try:
        with _open_regular(path, error_cls) as fh:
            shape, fortran, dtype, hlen = _header(fh, str(path), error_cls)
            if dtype.hasobject:
                raise error_cls(f"{path} holds Python objects (dtype {dtype}); artrack never unpickles")
            n = int(np.prod(shape, dtype=object)) if shape else 1
            nbytes = n * dtype.itemsize
            size = path.stat().st_size
            have = available_memory()
            if have is not None and nbytes > have:
                raise error_cls(f"{path}: its array declares {nbytes} bytes, more than the {have} bytes of memory "
                                "available")
            if hlen + nbytes != size:
                raise error_cls(f"{path}: its header declares shape {shape} of {dtype} ({nbytes} bytes) but the "
                                f"file holds {size - hlen} bytes (corrupt or truncated file)")
            data = fh.read(nbytes)
    except ArtrackError:
        raise
    except _READ_ERRORS as exc:
        raise error_cls(f"{path}: cannot read the .npy ({type(exc).__name__}: {exc})") from None
    arr = np.frombuffer(data, dtype=dtype) if nbytes else np.empty(0, dtype=dtype)
    return arr.reshape(shape, order="F" if fortran else "C").copy()
