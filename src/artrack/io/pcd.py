"""PCD files, the Point Cloud Library's format: ASCII, binary and binary_compressed.

A PCD file is a text header, then the points::

    # .PCD v0.7 - Point Cloud Data file format     (comments start with '#')
    VERSION 0.7
    FIELDS x y z rgb           one name a field ('_' is PCL's padding)
    SIZE 4 4 4 4               bytes of one element: 1, 2, 4 or 8
    TYPE F F F U               F float, I signed, U unsigned integer
    COUNT 1 1 1 1              elements a field (optional: all 1)
    WIDTH 640
    HEIGHT 480                 1 for an unorganised cloud
    VIEWPOINT 0 0 0 1 0 0 0    optional, ignored: PCL never applies it to the points
    POINTS 307200              WIDTH × HEIGHT (optional: that product)
    DATA binary                ascii, binary or binary_compressed

* ``ascii``: one line a point, its fields' elements separated by white space;
* ``binary``: the points packed one after another, each the fields in order
  (little-endian, as PCL writes on every platform it runs on);
* ``binary_compressed``: two little-endian ``uint32`` (the compressed and the
  uncompressed size), then the LZF-compressed (:func:`lzf_decompress`) fields
  one after another: every point's x, then every point's y, ...

Only ``x y z`` are kept (metres, as stored; other fields are ignored); a point
with a NaN coordinate is dropped (an organised cloud marks a pixel without depth
so) by the caller. Every malformed header, a body shorter than the header
declares and a corrupt compressed block raise
:class:`~artrack.errors.PointCloudError` naming the file (and the header line).
"""

from __future__ import annotations

import struct

import numpy as np

from ..errors import PointCloudError, short

__all__ = ["parse_pcd", "write_pcd", "lzf_decompress", "PCD_ENCODINGS"]

PCD_ENCODINGS = ("ascii", "binary", "binary_compressed")
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_KINDS = {"F": "f", "I": "i", "U": "u"}
#: a header is a dozen short lines; more than this before ``DATA`` is not a PCD file
_MAX_HEADER_BYTES = 64 * 1024
#: fields a point may have, and elements a field: far above any sensor's (PCL's widest point type has 80 floats)
_MAX_FIELDS = 1024
_MAX_COUNT = 1 << 16


def _header(raw: bytes, where: str) -> tuple[dict, int]:
    """``({key: [words]}, offset of the body)`` of a PCD file's bytes; errors name ``where`` and the line."""
    head: dict = {}
    pos, line_no = 0, 0
    while True:
        end = raw.find(b"\n", pos, _MAX_HEADER_BYTES + 1)
        if end < 0:
            if len(raw) <= _MAX_HEADER_BYTES:
                raise PointCloudError(f"{where}: PCD header has no DATA line (truncated file, or not a PCD file?)")
            raise PointCloudError(f"{where}: no PCD header (no DATA line in its first {_MAX_HEADER_BYTES} bytes)")
        line_no += 1
        try:
            text = raw[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise PointCloudError(f"{where}: PCD header line {line_no} is not ASCII text "
                                  "(not a PCD file?)") from None
        pos = end + 1
        if not text or text.startswith("#"):
            continue
        key, *words = text.split()
        if key not in _KEYS and (key[0] in "+-.0123456789" or key.lower() == "nan"):
            raise PointCloudError(f"{where}: PCD header has no DATA line before its points (line {line_no})")
        if key not in _KEYS:
            raise PointCloudError(f"{where}: PCD header line {line_no}: unknown entry {short(key, 40)} (expected "
                                  f"one of {', '.join(_KEYS)}; not a PCD file?)")
        if key in head:
            raise PointCloudError(f"{where}: PCD header line {line_no}: {key} given twice")
        head[key] = (line_no, words)
        if key == "DATA":
            return head, pos


def _ints(head: dict, key: str, where: str, n: int | None = None, lo: int = 0, hi: int | None = None) -> list:
    line, words = head[key]
    if n is not None and len(words) != n:
        raise PointCloudError(f"{where}: PCD header line {line}: {key} has {len(words)} value(s), expected {n} "
                              "(one a field)" if key in ("SIZE", "TYPE", "COUNT") else
                              f"{where}: PCD header line {line}: {key} takes {n} value(s), got {len(words)}")
    try:
        values = [int(w) for w in words]
    except ValueError:
        raise PointCloudError(f"{where}: PCD header line {line}: {key} must be integers, got "
                              f"{short(' '.join(words), 60)}") from None
    for v in values:
        if v < lo or (hi is not None and v > hi):
            raise PointCloudError(f"{where}: PCD header line {line}: {key} value {v} is outside "
                                  f"[{lo}, {hi if hi is not None else '...'}]")
    return values


def _layout(head: dict, where: str):
    """``(names, dtype of one point (little-endian), number of points, encoding)`` from a parsed header."""
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH", "DATA"):
        if key not in head:
            raise PointCloudError(f"{where}: PCD header has no {key} line")
    f_line, names = head["FIELDS"]
    if not names:
        raise PointCloudError(f"{where}: PCD header line {f_line}: FIELDS names no field")
    if len(names) > _MAX_FIELDS:
        raise PointCloudError(f"{where}: PCD header line {f_line}: {len(names)} fields (at most {_MAX_FIELDS})")
    nf = len(names)
    sizes = _ints(head, "SIZE", where, nf, 1, 8)
    t_line, types = head["TYPE"]
    if len(types) != nf:
        raise PointCloudError(f"{where}: PCD header line {t_line}: TYPE has {len(types)} value(s), expected {nf} "
                              "(one a field)")
    counts = _ints(head, "COUNT", where, nf, 1, _MAX_COUNT) if "COUNT" in head else [1] * nf
    fmts = []
    for name, size, typ in zip(names, sizes, types):
        kind = _KINDS.get(typ.upper())
        if kind is None or size not in (1, 2, 4, 8) or (kind == "f" and size not in (4, 8)):
            raise PointCloudError(f"{where}: PCD header line {t_line}: field {short(name, 40)} has TYPE "
                                  f"{short(typ, 10)} with SIZE {size} (F takes 4 or 8, I and U 1, 2, 4 or 8)")
        fmts.append(f"<{kind}{size}")
    for axis in "xyz":
        if axis not in names:
            raise PointCloudError(f"{where}: PCD fields {short(names, 60)} have no {axis!r} (x, y, z are needed)")
        i = names.index(axis)
        if counts[i] != 1:
            raise PointCloudError(f"{where}: PCD field {axis!r} has COUNT {counts[i]}; a coordinate is one number")
    width = _ints(head, "WIDTH", where, 1)[0]
    height = _ints(head, "HEIGHT", where, 1)[0] if "HEIGHT" in head else 1
    n = width * height
    if "POINTS" in head:
        points = _ints(head, "POINTS", where, 1)[0]
        if points != n:
            raise PointCloudError(f"{where}: PCD header line {head['POINTS'][0]}: POINTS {points} is not WIDTH × "
                                  f"HEIGHT = {width} × {height} = {n}")
    d_line, data = head["DATA"]
    if len(data) != 1 or data[0].lower() not in PCD_ENCODINGS:
        raise PointCloudError(f"{where}: PCD header line {d_line}: DATA {short(' '.join(data), 40)} is not one of "
                              f"{', '.join(PCD_ENCODINGS)}")
    # field i is stored as f"f{i}": PCL repeats the padding name '_'
    dtype = np.dtype([(f"f{i}", fmt, (c,)) if c > 1 else (f"f{i}", fmt) for i, (fmt, c) in
                      enumerate(zip(fmts, counts))])
    return names, counts, dtype, n, data[0].lower()


def lzf_decompress(data: bytes, size: int, where: str = "LZF data") -> bytes:
    """The ``size`` bytes that the LZF stream ``data`` (liblzf's format, PCL's ``binary_compressed``) expands to.

    A control byte ``c < 32`` is followed by ``c + 1`` literal bytes; otherwise ``c >> 5`` (7: plus the
    next byte) + 2 bytes are copied from ``(c & 31) << 8`` + the next byte + 1 bytes back in the output
    (the copy may overlap what it writes, repeating a pattern). A stream that reads past its end, refers
    before the output's start or expands to another size than ``size`` is a
    :class:`~artrack.errors.PointCloudError` naming ``where``.
    """
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        c = data[i]
        i += 1
        if c < 32:
            run = c + 1
            if i + run > n:
                raise PointCloudError(f"{where}: corrupt LZF data (a literal run passes the end of the block)")
            out += data[i:i + run]
            i += run
        else:
            length = c >> 5
            if length == 7:
                if i >= n:
                    raise PointCloudError(f"{where}: corrupt LZF data (a back reference passes the end)")
                length += data[i]
                i += 1
            if i >= n:
                raise PointCloudError(f"{where}: corrupt LZF data (a back reference passes the end)")
            back = ((c & 0x1F) << 8) + data[i] + 1
            i += 1
            length += 2
            start = len(out) - back
            if start < 0:
                raise PointCloudError(f"{where}: corrupt LZF data (a back reference before the start)")
            if back >= length:
                out += out[start:start + length]
            else:  # overlapping: the last `back` bytes repeat
                pattern = bytes(out[start:])
                out += (pattern * (length // back + 1))[:length]
        if len(out) > size:
            raise PointCloudError(f"{where}: corrupt LZF data (expands past the {size} bytes its header declares)")
    if len(out) != size:
        raise PointCloudError(f"{where}: corrupt LZF data (expands to {len(out)} bytes, its header declares {size})")
    return bytes(out)


def parse_pcd(raw: bytes, where: str) -> np.ndarray:
    """The points (K, 3) float64 of a PCD file's bytes ``raw`` (``where`` names it in errors), NaNs kept."""
    head, offset = _header(raw, where)
    names, counts, dtype, n, encoding = _layout(head, where)
    body = raw[offset:]
    cols = [names.index(a) for a in "xyz"]
    if encoding == "ascii":
        width = sum(counts)
        starts = np.concatenate([[0], np.cumsum(counts)])[:-1]
        lines = body.split(b"\n", n)
        rows = [ln for ln in lines[:n]]
        if len(rows) < n or (n and not rows[-1].strip()):
            raise PointCloudError(f"{where}: PCD body holds fewer than the {n} points its header declares")
        out = np.empty((n, 3))
        for k, ln in enumerate(rows):
            words = ln.split()
            if len(words) != width:
                raise PointCloudError(f"{where}: PCD point {k} (line {head['DATA'][0] + 1 + k}) has {len(words)} "
                                      f"value(s), the header's fields take {width}")
            try:
                out[k] = [float(words[starts[c]]) for c in cols]
            except ValueError:
                raise PointCloudError(f"{where}: PCD point {k} (line {head['DATA'][0] + 1 + k}) holds a value that "
                                      f"is not a number: {short(ln[:60].decode('ascii', 'replace'), 60)}") from None
        return out
    if encoding == "binary":
        if len(body) < n * dtype.itemsize:
            raise PointCloudError(f"{where}: PCD body holds {len(body)} bytes, fewer than the {n} points × "
                                  f"{dtype.itemsize} bytes its header declares (truncated file?)")
        rec = np.frombuffer(body, dtype=dtype, count=n)
        return np.stack([rec[f"f{c}"].astype(np.float64) for c in cols], axis=1).reshape(n, 3)
    # binary_compressed: sizes, then the LZF block of the fields one after another
    if len(body) < 8:
        raise PointCloudError(f"{where}: PCD binary_compressed body has no sizes (truncated file?)")
    packed, unpacked = struct.unpack("<II", body[:8])
    if unpacked != n * dtype.itemsize:
        raise PointCloudError(f"{where}: PCD binary_compressed block expands to {unpacked} bytes; {n} points × "
                              f"{dtype.itemsize} bytes are {n * dtype.itemsize}")
    if len(body) - 8 < packed:
        raise PointCloudError(f"{where}: PCD binary_compressed block holds {len(body) - 8} bytes, fewer than the "
                              f"{packed} its header declares (truncated file?)")
    plain = lzf_decompress(body[8:8 + packed], unpacked, where) if n else b""
    out = np.empty((n, 3))
    offset = 0
    for i in range(len(names)):  # field-major: every point's element(s) of field i, then field i + 1
        item = dtype[f"f{i}"]
        if i in cols:
            out[:, cols.index(i)] = np.frombuffer(plain, dtype=item.base, count=n, offset=offset)
        offset += n * item.itemsize
    return out


def write_pcd(path, points, encoding: str = "binary") -> None:
    """Write points (K, 3) as a PCD file of float x y z (``encoding``: "ascii" or "binary"), atomically."""
    from ._files import atomic_path

    if encoding not in ("ascii", "binary"):
        raise PointCloudError(f"write_pcd writes ascii or binary PCD files, not {short(encoding)}")
    P = np.asarray(points, dtype="<f4").reshape(-1, 3)
    head = (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
            f"COUNT 1 1 1\nWIDTH {len(P)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(P)}\nDATA {encoding}\n")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(head.encode("ascii"))
        if encoding == "binary":
            fh.write(P.tobytes())
        else:
            fh.write("".join(f"{x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in P).encode("ascii"))
