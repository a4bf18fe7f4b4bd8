"""The run viewer: one self-contained HTML file that shows a tracking run in 3-D.

:func:`viewer_html` turns a run folder (``artrack track --out DIR``) into a
single HTML page — its scripts, styles and data inline, no request to any
server, so it opens offline from disk and can be mailed — that draws, frame
by frame, the point cloud, the estimated skeleton dressed in its skin (the
model's cylinders of radius ``radii[b]`` around every bone), the recorded
skeleton where the run has one, and under the view the per-frame error curve
with a cursor. A run with no recording to compare with (clouds alone) has no
error curve; there the curve is the ground-truth-free fit measure of every
tracked frame (the share of points within 3 cm of the skin, and their mean
distance: ``metrics.json``'s ``fit_share_per_frame`` and
``fit_distance_per_frame_m``) with the lost frames marked. Orbit, zoom and pan
with the mouse; play/pause, a frame slider, and ``view.html?frame=N`` to open
at frame N. The scene is shown in the tracker's canonical frame (+Y up): a run
written in its input's frame (a camera's, Y down) is turned by its
``to_canonical``, so that the person stands upright on the screen.

The renderer is a small hand-written Canvas 2-D one (``viewer.js``, a few
hundred lines) rather than a WebGL library: the scene is a few dozen
cylinders and a thousand points, which a 2-D canvas draws at screen rate
with a depth-sorted painter's algorithm; it needs no GPU (it renders the same
in a headless browser, where WebGL may be off), and it keeps the page tens of
kilobytes instead of the ~700 kB of a bundled three.js.

The data travels as one binary blob, deflate-compressed and base64-encoded,
that the page inflates with the browser's ``DecompressionStream``:
coordinates are int16 in units of ``quantum`` metres (1 mm unless the scene
spans more than ±32 m) about the scene's centre, and every frame keeps at
most ``max_points`` of its points (drawn without replacement, seeded, so the
same run gives the same file). Inside each frame the points are ordered along
a space-filling path (sorted by a coarse grid cell) so that the
deltas that are stored instead of the coordinates stay small and compress.
"""

from __future__ import annotations

import base64
import json
import zlib
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, RunDirError

__all__ = ["viewer_data", "viewer_html", "write_viewer"]

DEFAULT_MAX_POINTS = 500


class _Blob:
    """Arrays packed one after the other (each 4-byte aligned), described by name, dtype, shape and offset."""

    def __init__(self):
        self.parts, self.index, self.size = [], {}, 0

    def add(self, name: str, array) -> None:
        a = np.ascontiguousarray(array)
        dtype = {np.dtype(np.int16): "int16", np.dtype(np.uint32): "uint32",
                 np.dtype(np.float32): "float32"}[a.dtype]
        self.index[name] = {"dtype": dtype, "shape": list(a.shape), "offset": self.size}
        raw = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        raw += b"\0" * (-len(raw) % 4)
        self.parts.append(raw)
        self.size += len(raw)

    def encoded(self) -> str:
        return base64.b64encode(zlib.compress(b"".join(self.parts), 9)).decode("ascii")


def _order(points: np.ndarray, cell: float) -> np.ndarray:
    """An ordering of ``points`` (K, 3) that visits them cell by cell (2-D grid in x, y), boustrophedon."""
    if len(points) == 0:
        return np.zeros(0, int)
    ij = np.floor(points[:, :2] / cell).astype(np.int64)
    row = ij[:, 1] - ij[:, 1].min()
    col = ij[:, 0] - ij[:, 0].min()
    col = np.where(row % 2 == 0, col, col.max() - col)  # snake through the rows: neighbours stay close
    return np.lexsort((points[:, 2], col, row))


def _radii(run) -> np.ndarray:
    if run.radii is not None:
        return np.asarray(run.radii, float)
    # a run folder of an older version: the tracking model's default skin, from the bone lengths
    from ..core.skeleton import anthropometric_radii

    p0 = np.asarray(run.positions[0], float)
    lengths = np.linalg.norm(p0[run.bones[:, 1]] - p0[run.bones[:, 0]], axis=-1)
    return anthropometric_radii(lengths, run.joint_names, run.bones)


def viewer_data(run, max_points: int = DEFAULT_MAX_POINTS, seed: int = 0) -> dict:
    """The page's data: ``{"meta": {...}, "blob": base64 text}``.

    ``run`` is a :class:`artrack.io.rundir.RunOutput` or a run folder. The
    meta holds the names, bones, radii (metres), metrics, frame time, the
    quantisation (``origin`` (3,) metres and ``quantum`` metres a unit) and the
    blob's index; the blob holds ``positions`` (T, J, 3) int16, ``truth``
    (T, L, 3) and ``truth_positions`` (T, J, 3) int16 where present,
    ``points`` (ΣK, 3) int16 as differences modulo 2^16 within each frame, ``counts`` (T,)
    uint32, ``error`` (T,) float32 metres (NaN at frame 0, which is given; NaN everywhere without a
    recording), and, where the run measured it, ``fit_share`` (T,) float32 (the share of points within
    ``meta["fit"]["near_m"]`` of the skin) and ``fit_distance`` (T,) float32 metres (NaN at frame 0). The
    meta's ``curve`` says what the page plots under the view: "error", "fit" (no recording: the fit measure,
    with ``meta["fit"]["lost_frames"]`` marked) or "none". Every coordinate is in the canonical frame
    (turned by the run's ``to_canonical`` where it has one).
    """
    from ..io.rundir import RunOutput, load_run

    if int(max_points) < 0:
        raise ArgumentError(f"max_points must be >= 0, got {max_points}")
    if not isinstance(run, RunOutput):
        run = load_run(run)
    pos = np.asarray(run.positions, float)
    T = len(pos)
    if T == 0:
        raise RunDirError("the run has no frames")
    rng = np.random.default_rng(seed)
    clouds = []
    for t in range(T):
        p = np.asarray(run.points[t], float).reshape(-1, 3) if t < len(run.points) else np.zeros((0, 3))
        p = p[np.all(np.isfinite(p), axis=1)]
        if len(p) > max_points:
            p = p[np.sort(rng.choice(len(p), int(max_points), replace=False))]
        clouds.append(p)
    truth = None if run.truth is None else np.asarray(run.truth, float)
    full = None if run.truth_positions is None else np.asarray(run.truth_positions, float)
    centre = np.asarray(run.camera_centre, float).reshape(3)
    turn = _canonical_rotation(run)
    if turn is not None:  # shown upright: the input's frame (a camera's, Y down) turned to the canonical
        pos, clouds = pos @ turn.T, [c @ turn.T for c in clouds]
        truth, full = (None if a is None else a @ turn.T for a in (truth, full))
        centre = turn @ centre
    every = [pos.reshape(-1, 3)] + [c for c in clouds if len(c)]
    every += [a.reshape(-1, 3) for a in (truth, full) if a is not None]
    allp = np.concatenate(every)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    origin = np.round((lo + hi) / 2, 3)
    half = float(np.max(np.maximum(hi - origin, origin - lo)))
    quantum = 1e-3 if half < 32.0 else float(np.ceil(half / 32.0)) * 1e-3

    def q(a):
        return np.clip(np.round((a - origin) / quantum), -32767, 32767).astype(np.int16)

    blob = _Blob()
    blob.add("positions", q(pos))
    if truth is not None:
        blob.add("truth", q(truth))
    if full is not None:
        blob.add("truth_positions", q(full))
    cell = max(0.05, 4 * quantum)
    deltas = []
    for c in clouds:
        qi = q(c[_order(c, cell)])
        # differences modulo 2^16: int16 arithmetic in the page undoes them exactly, whatever the jump
        deltas.append(np.diff(qi, axis=0, prepend=np.zeros((1, 3), np.int16)))
    blob.add("points", np.concatenate(deltas) if deltas else np.zeros((0, 3), np.int16))
    blob.add("counts", np.array([len(c) for c in clouds], np.uint32))
    err = np.full(T, np.nan, np.float32)
    if run.error_per_frame is not None and len(run.error_per_frame) == T - 1:
        err[1:] = run.error_per_frame
    elif truth is not None:
        ee = np.asarray(run.end_effectors)
        err[1:] = np.linalg.norm(pos[1:, ee] - truth[1:], axis=-1).mean(axis=1)
    blob.add("error", err)
    m = run.metrics
    fit = _fit_series(m, T)
    if fit is not None:
        blob.add("fit_share", fit.pop("share"))
        blob.add("fit_distance", fit.pop("distance"))
    curve = "error" if np.isfinite(err).any() else "fit" if fit is not None else "none"

    def num(k):
        v = m.get(k)
        return None if v is None or not np.isfinite(v) else float(v)

    meta = {
        "format": 1, "frames": T, "frame_time": float(run.frame_time),
        "origin": origin.tolist(), "quantum": quantum,
        "joint_names": list(run.joint_names), "bones": np.asarray(run.bones).astype(int).tolist(),
        "end_effectors": np.asarray(run.end_effectors).astype(int).tolist(),
        "radii": [round(float(r), 4) for r in _radii(run)],
        "camera_centre": [round(float(v), 4) for v in centre],
        "curve": curve, "fit": fit, "turned_to_canonical": turn is not None,
        "points_shown": int(max_points), "radii_from_run": run.radii is not None,
        "run": {"clip": str(m.get("clip", "")), "prior": str(m.get("prior", "")),
                "particles": m.get("particles"), "error_m": num("error_m"),
                "smoothness_m": num("smoothness_m"), "fps": num("fps"), "seed": m.get("seed")},
        "arrays": blob.index,
    }
    return {"meta": meta, "blob": blob.encoded()}


def _canonical_rotation(run):
    """(3, 3) the run's input -> canonical rotation, or None when it has none or it is the identity."""
    T = getattr(run, "to_canonical", None)
    if T is None:
        return None
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return None
    frame = (run.metrics.get("coordinates") or {}).get("frame") if isinstance(run.metrics, dict) else None
    if frame == "canonical" or np.allclose(T[:3, :3], np.eye(3)):
        return None  # the outputs are in the canonical frame already
    return T[:3, :3]


def _fit_series(metrics: dict, T: int):
    """The fit measure per frame from ``metrics`` (T − 1 tracked frames): ``{"share", "distance"}`` (T,)
    float32 with NaN at frame 0 and where a frame has none, ``near_m`` and ``lost_frames``; None without one."""
    share, dist = metrics.get("fit_share_per_frame"), metrics.get("fit_distance_per_frame_m")
    if not isinstance(share, list) or not isinstance(dist, list) or len(share) != T - 1 or len(dist) != T - 1:
        return None

    def series(values):
        out = np.full(T, np.nan, np.float32)
        for i, v in enumerate(values):
            if isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v):
                out[i + 1] = v
        return out

    lost = metrics.get("lost_frames")
    lost = [int(f) for f in lost if isinstance(f, int) and not isinstance(f, bool) and 0 < f < T] \
        if isinstance(lost, list) else []
    near = metrics.get("fit_near_m")
    return {"share": series(share), "distance": series(dist), "lost_frames": lost,
            "near_m": float(near) if isinstance(near, (int, float)) and not isinstance(near, bool) else None}


def _template(name: str) -> str:
    return resources.files("artrack.viz").joinpath("web", name).read_text(encoding="utf-8")


def _json_for_html(obj) -> str:
    # inside <script type="application/json">: no "</script>" or "<!--" can appear
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def viewer_html(run, max_points: int = DEFAULT_MAX_POINTS, title: str | None = None) -> str:
    """The viewer page of ``run`` (a run folder or :class:`~artrack.io.rundir.RunOutput`), as text."""
    data = viewer_data(run, max_points=max_points)
    r = data["meta"]["run"]
    if title is None:
        title = f"artrack: {r['clip']}, {r['prior']} prior, {r['particles']} particles"
    html = _template("viewer.html")
    parts = {"__TITLE__": _escape(title), "__STYLE__": _template("viewer.css"),
             "__SCRIPT__": _template("viewer.js"), "__META__": _json_for_html(data["meta"]),
             "__BLOB__": data["blob"]}
    for k, v in parts.items():
        html = html.replace("{{" + k + "}}", v)
    return html


def _escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


def write_viewer(run, out, max_points: int = DEFAULT_MAX_POINTS) -> Path:
    """Write the viewer page of ``run`` to ``out`` (atomically); returns the path."""
    from ..io._files import write_text_atomic

    out = Path(out)
    write_text_atomic(out, viewer_html(run, max_points=max_points))
    return out
