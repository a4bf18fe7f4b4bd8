"""A bounded fuzz pass over the point-cloud readers (issue 15): only ArtrackError may escape.

Seeded mutation loops (so a failure names the seed that reproduces it), each
stopped after ``BUDGET_S`` seconds or ``MAX_CASES`` cases, whichever comes
first: byte-level mutations (flips, overwrites, truncations, duplications,
insertions) of valid ``.npz`` (stored and deflated, so the ``.npy`` headers
are exposed too) and PLY (ASCII and binary) files, header-token mutations of
PLY files, and random JSON values for ``intrinsics.json``. A reader may accept
a mutated file (many mutations keep it valid) but must then return finite
points; anything else than an ArtrackError (a MemoryError, an IndexError, a
zipfile.BadZipFile ...) fails the test.
"""

from __future__ import annotations

import json
import time
import zipfile

import numpy as np
import pytest

from artrack.errors import ArtrackError
from artrack.io import load_point_clouds, save_npz, write_ply

BUDGET_S = 2.0
MAX_CASES = 1500


def _mutate(raw: bytes, rng: np.random.Generator, focus: int | None = None) -> bytes:
    b = bytearray(raw)
    for _ in range(int(rng.integers(1, 5))):
        if not b:
            break
        hi = len(b) if focus is None or rng.random() < 0.3 else min(len(b), focus)
        i = int(rng.integers(0, hi))
        op = int(rng.integers(0, 6))
        if op == 0:
            b[i] ^= 1 << int(rng.integers(0, 8))
        elif op == 1:
            n = int(rng.integers(1, 9))
            b[i:i + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        elif op == 2:
            del b[i:]
        elif op == 3:
            n = int(rng.integers(1, 64))
            b[i:i] = b[i:i + n]
        elif op == 4:
            b[i:i] = rng.choice([b"9999999999", b"-1", b"(", b"'", b"\x00", b"nan", b" ", b"\n"])
        else:
            n = int(rng.integers(1, 16))
            del b[i:i + n]
    return bytes(b)


def _loop(seed: int, make_case, check):
    rng = np.random.default_rng(seed)
    start, cases = time.perf_counter(), 0
    while time.perf_counter() - start < BUDGET_S and cases < MAX_CASES:
        case_seed = int(rng.integers(2 ** 31))
        path = make_case(np.random.default_rng(case_seed))
        try:
            seq = load_point_clouds(path)
        except ArtrackError:
            pass
        except BaseException as exc:  # noqa: B036 - the point of the test: nothing else may escape
            pytest.fail(f"case seed {case_seed}: {type(exc).__name__}: {exc}")
        else:
            check(seq)
        cases += 1
    assert cases > 20  # the loop ran


def _finite(seq):
    for f in seq.frames:
        assert f.ndim == 2 and f.shape[1] == 3 and np.all(np.isfinite(f))


def _seeds(tmp_path):
    rng = np.random.default_rng(0)
    frames = [rng.normal(size=(6, 3)), rng.normal(size=(3, 3))]
    save_npz(tmp_path / "deflated.npz", frames, camera={"position": [0.0, 1.0, 3.0]}, truth=np.zeros((2, 2, 3)),
             truth_names=["a", "b"], frame_time=0.04)
    with zipfile.ZipFile(tmp_path / "deflated.npz") as zin, \
            zipfile.ZipFile(tmp_path / "stored.npz", "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info))
    return [(tmp_path / n).read_bytes() for n in ("deflated.npz", "stored.npz")]


def test_fuzz_npz(tmp_path):
    seeds = _seeds(tmp_path)
    target = tmp_path / "case.npz"

    def make(rng):
        raw = seeds[int(rng.integers(len(seeds)))]
        target.write_bytes(_mutate(raw, rng))
        return target

    _loop(1, make, _finite)


def _ply_seeds(tmp_path):
    pts = np.random.default_rng(2).normal(size=(5, 3))
    out = []
    for binary in (False, True):
        p = tmp_path / f"seed{int(binary)}.ply"
        write_ply(p, pts, binary=binary)
        out.append(p.read_bytes())
    return out


def test_fuzz_ply_bytes(tmp_path):
    seeds = _ply_seeds(tmp_path)
    d = tmp_path / "frames"
    d.mkdir()

    def make(rng):
        raw = seeds[int(rng.integers(len(seeds)))]
        (d / "f0.ply").write_bytes(_mutate(raw, rng, focus=raw.find(b"end_header") + 11))
        return d

    _loop(2, make, _finite)


def test_fuzz_ply_header_tokens(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    words = ["ply", "format", "ascii", "binary_little_endian", "binary_big_endian", "1.0", "element", "vertex",
             "face", "property", "list", "uchar", "int", "float", "double", "x", "y", "z", "-5", "0", "3",
             "1000000000000", "abc", "comment", "end_header", ""]

    def make(rng):
        lines = ["format ascii 1.0", "element vertex 3", "property float x", "property float y",
                 "property float z"]
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(len(lines)))
            tok = lines[i].split()
            j = int(rng.integers(len(tok) + 1))
            if rng.random() < 0.5 and tok:
                tok[min(j, len(tok) - 1)] = str(rng.choice(words))
            else:
                tok.insert(j, str(rng.choice(words)))
            lines[i] = " ".join(tok)
            if rng.random() < 0.2:
                lines.insert(int(rng.integers(len(lines) + 1)), " ".join(rng.choice(words, 3)))
        body = b"0 0 0\n1 1 1\n2 2 2\n" if rng.random() < 0.5 else bytes(rng.integers(0, 256, 36, dtype=np.uint8))
        (d / "f0.ply").write_bytes(("ply\n" + "\n".join(lines) + "\nend_header\n").encode() + body)
        return d

    _loop(3, make, _finite)


def test_fuzz_intrinsics(tmp_path):
    import imageio.v3 as iio

    d = tmp_path / "depth"
    d.mkdir()
    img = np.zeros((3, 4), np.uint16)
    img[1, 1] = 1000
    iio.imwrite(d / "d0.png", img)
    values = [0, 1, -1, 500.0, 1e308, -1e308, True, False, None, "500", [], {}, [1, 2, 3], [[1, 0, 0], [0, 1, 0]],
              np.eye(3).tolist(), (2 * np.eye(3)).tolist(), [float("nan")] * 3, [0, 0, float("inf")], 1e-300]
    keys = ["fx", "fy", "cx", "cy", "depth_scale", "rotation", "position", "other"]
    good = {"fx": 500.0, "fy": 500.0, "cx": 2.0, "cy": 1.0}

    def make(rng):
        r = rng.random()
        if r < 0.6:
            d_ = dict(good)
            for _ in range(int(rng.integers(1, 4))):
                k = str(rng.choice(keys))
                if rng.random() < 0.2:
                    d_.pop(k, None)
                else:
                    d_[k] = values[int(rng.integers(len(values)))]
            text = json.dumps(d_)
        elif r < 0.8:
            text = json.dumps(values[int(rng.integers(len(values)))])
        else:
            text = _mutate(json.dumps(good).encode(), rng).decode("latin-1")
        (d / "intrinsics.json").write_text(text, encoding="latin-1")
        return d

    _loop(4, make, _finite)
