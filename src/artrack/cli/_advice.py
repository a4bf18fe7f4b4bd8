"""Input mistakes: a file of point clouds, or an image, given where a BVH clip goes.

``artrack track clouds.npz --out D`` used to fail deep in the BVH reader with
"no MOTION section … (truncated file?)", true but no help. :func:`clip_mistake`
recognises what the file is instead — by its first bytes (the PNG and JPEG
signatures, a zip archive as NumPy's ``.npz`` is, NumPy's ``.npy`` magic,
``ply`` and PCD headers, a ROS bag) and, where the bytes say nothing, by its
suffix — and the command says to use ``--points``. It only ever reads the first
bytes of a regular file, without blocking; anything else (a folder of clouds
aside) is left to the ordinary reading, which names its own problem.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["clip_mistake", "CLOUD_SUFFIXES", "IMAGE_SUFFIXES"]

#: the point-cloud files ``--points`` reads (and a RealSense recording)
CLOUD_SUFFIXES = {".npz": "a NumPy .npz archive", ".npy": "a NumPy .npy array", ".ply": "a PLY file",
                  ".pcd": "a PCD file", ".bag": "a RealSense .bag recording", ".db3": "a ROS 2 .db3 recording"}
IMAGE_SUFFIXES = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF"}

#: (first bytes, what they are, whether clouds (else an image))
_MAGIC = ((b"\x89PNG\r\n\x1a\n", "PNG", False), (b"\xff\xd8\xff", "JPEG", False),
          (b"PK\x03\x04", "a zip archive (NumPy's .npz is one)", True), (b"\x93NUMPY", "a NumPy .npy array", True),
          (b"ply\n", "a PLY file", True), (b"ply\r\n", "a PLY file", True), (b"# .PCD", "a PCD file", True),
          (b"VERSION ", "a PCD file", True), (b"#ROSBAG", "a ROS bag (RealSense .bag) recording", True),
          (b"SQLite format 3\0", "an SQLite (ROS 2 .db3) recording", True))


def _head(path: Path, n: int = 16) -> bytes | None:
    """The first ``n`` bytes of the regular file ``path``; None for anything else or when it cannot be read."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return None
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except (OSError, ValueError):
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        return os.read(fd, n)
    except OSError:
        return None
    finally:
        os.close(fd)


def clip_mistake(path, option: str = "the clip") -> str | None:
    """What to say when ``path``, given as ``option`` (a BVH clip), holds point clouds or an image; else None.

    The advice names ``--points``: clouds go there, and depth images in a folder given there.
    """
    from ..errors import short

    p = Path(path)
    shown = short(str(p))
    try:
        is_dir = p.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if is_dir:
        return (f"{shown} is a folder, not a BVH clip: a folder of point clouds (.ply, .npy, .pcd or depth "
                f"images) is tracked with --points FOLDER (artrack track --points {shown} --out DIR)")
    head = _head(p)
    what, clouds = None, None
    if head:
        for magic, name, is_clouds in _MAGIC:
            if head.startswith(magic):
                what, clouds = name, is_clouds
                break
        if what is None and head.lstrip().upper().startswith(b"HIERARCHY"):
            return None  # a BVH file, whatever its suffix
    suffix = p.suffix.lower()
    if what is None and suffix in CLOUD_SUFFIXES:
        what, clouds = CLOUD_SUFFIXES[suffix], True
    if what is None and suffix in IMAGE_SUFFIXES:
        what, clouds = IMAGE_SUFFIXES[suffix], False
    if what is None:
        return None
    if clouds:
        return (f"{shown} looks like point clouds ({what}), not a BVH clip given as {option}: use --points FILE "
                f"(artrack track --points {shown} --out DIR)")
    return (f"{shown} looks like an image ({what}), not a BVH clip given as {option}: use --points FILE; depth "
            f"images go in a folder with their intrinsics.json (artrack track --points FOLDER --out DIR)")
