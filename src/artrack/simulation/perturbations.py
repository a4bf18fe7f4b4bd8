"""Sensor and data regimes under which a motion prior should matter (the study of :mod:`.study`).

Each regime is a plain option of :func:`artrack.tracking.run.prepare_clip`
(and so of ``artrack sweep``):

* ``points`` — points a frame K (100, 300, 1000): fewer points, weaker evidence;
* ``depth_noise`` — a factor on the stereo camera's disparity noise σ_d (×1, ×3), so
  the depth noise σ_z = z² σ_d / (f B) grows by the same factor;
* ``occlusion`` — ``(start, stop)`` fractions of the clip during which an occluder
  stands between the camera and the subject and hides the half of the body on the
  image's right (every point whose camera-x coordinate lies beyond the subject's
  centre line that frame): the filter gets no evidence on that side and must lean on
  its prior;
* ``frame_step`` — keep every k-th frame (2: 30 Hz recordings tracked at 15 Hz), so
  the frame-to-frame motion doubles.

The occluder is a mask on the rendered cloud rather than a surface of its own: a
real occluder's points would lie outside the subject's crop box, which removes them.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError

__all__ = ["parse_occlusion", "occlusion_frames", "occlude", "format_occlusion"]


def parse_occlusion(text) -> tuple[float, float] | None:
    """``"0.3:0.7"`` (fractions of the clip) -> ``(0.3, 0.7)``; ``None``/``""``/``"none"`` -> None."""
    if text is None:
        return None
    if isinstance(text, (tuple, list)):
        parts = list(text)
    else:
        s = str(text).strip().lower()
        if s in ("", "none", "off"):
            return None
        parts = s.split(":")
    if len(parts) != 2:
        raise ArgumentError(f"occlusion must read START:STOP (fractions of the clip, e.g. 0.3:0.7), got {text!r}")
    try:
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise ArgumentError(f"occlusion must read START:STOP with numbers, got {text!r}") from None
    if not (0.0 <= a < b <= 1.0):
        raise ArgumentError(f"occlusion START:STOP must satisfy 0 <= START < STOP <= 1, got {text!r}")
    return (a, b)


def format_occlusion(window) -> str | None:
    return None if window is None else f"{window[0]:g}:{window[1]:g}"


def occlusion_frames(n_frames: int, window) -> np.ndarray:
    """(T,) bool: the frames the occluder covers. Frame 0 (the given pose) is never occluded."""
    mask = np.zeros(int(n_frames), dtype=bool)
    if window is None:
        return mask
    a, b = window
    t = np.arange(n_frames) / max(n_frames - 1, 1)
    mask[(t >= a) & (t < b)] = True
    mask[0] = False
    return mask


def occlude(clouds: list, camera, body_positions, window) -> list:
    """The clouds with the image-right half of the body hidden on the occluded frames.

    Parameters
    ----------
    clouds : list of T arrays (K_t, 3), world metres
    camera : the :class:`~artrack.simulation.sensor.StereoCamera` that saw them
    body_positions : (T, J, 3) metres — the recorded points of the body (their mean is the
        subject's centre line in the image)
    window : ``(start, stop)`` fractions of the clip, or None (the clouds unchanged)
    """
    if window is None:
        return list(clouds)
    pos = np.asarray(body_positions, float)
    mask = occlusion_frames(len(clouds), window)
    out = []
    for t, pts in enumerate(clouds):
        if not mask[t] or len(pts) == 0:
            out.append(pts)
            continue
        centre_x = camera.to_camera(pos[t].mean(axis=0))[0]
        keep = camera.to_camera(pts)[:, 0] <= centre_x
        out.append(np.ascontiguousarray(pts[keep]))
    return out
