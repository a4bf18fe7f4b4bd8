"""Where the simulated camera stands: where a real one would, to film the whole recorded path.

The default stereo camera (:meth:`StereoCamera.looking_at`) stands 3 m in front
of the subject's first pose, at chest height, facing it: right for a person
who stays in place (the paper's sequences), useless for an 8 m walk, which
leaves its 64° × 50° field of view within a few steps — or walks into it.

:func:`frame_path` keeps that camera whenever it sees every recorded point of
every frame (so clips of a person standing in place are filmed exactly as
before). Otherwise it stands the camera beside the path, as a person filming
a walk would: looking horizontally at the middle of the path's bounding box,
perpendicular to the path's principal horizontal direction, on the side the
subject first faces, and far enough back that the box (with ``margin`` on
each side) fits the field of view horizontally and vertically:

    d = depth_half + max(W / tan(hfov / 2), H / tan(vfov / 2))

with W, H the box's half-width along the path and half-height, and
depth_half its half-depth towards the camera. The farther camera sees the
subject smaller and its stereo depth noise grows as d² (:meth:`StereoCamera.depth_sigma`).

:func:`visible_fraction` says, per frame, how much of the subject is inside
the image: a tracker fed a subject that left the view is reported, not
silently lost (``metrics.json``'s ``out_of_view_frames``).
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError
from .body import subject_frame
from .sensor import StereoCamera

__all__ = ["frame_path", "visible_fraction"]

_UP = np.array([0.0, 1.0, 0.0])


def visible_fraction(camera: StereoCamera, positions, margin_px: float = 0.0) -> np.ndarray:
    """(T,) fraction of the points ``positions`` (T, J, 3) that project inside the image, in front of it."""
    P = np.asarray(positions, float)
    if P.ndim == 2:
        P = P[None]
    if P.ndim != 3 or P.shape[-1] != 3:
        raise ArgumentError(f"positions must have shape (T, J, 3), got {np.shape(positions)}")
    uvz = camera.project(P.reshape(-1, 3)).reshape(P.shape)
    u, v, z = uvz[..., 0], uvz[..., 1], uvz[..., 2]
    inside = (z > 0.1) & (u >= margin_px) & (u <= camera.width - 1 - margin_px) \
        & (v >= margin_px) & (v <= camera.height - 1 - margin_px)
    return inside.mean(axis=1)


def frame_path(positions, joint_names=None, *, distance: float = 3.0, margin: float = 0.1,
               camera: StereoCamera | None = None) -> tuple[StereoCamera, dict]:
    """A camera that films every frame of ``positions`` (T, J, 3), and a record of where it stands.

    ``camera`` gives the intrinsics (default :class:`StereoCamera`'s); ``distance`` the front camera's
    distance (m). Returns ``(camera, placement)`` with ``placement`` JSON-ready: ``mode`` ("front" or
    "side"), ``position`` and ``target`` (m), ``distance_m`` from the target, ``path_extent_m``.
    """
    P = np.asarray(positions, float)
    if P.ndim != 3 or P.shape[-1] != 3 or len(P) == 0:
        raise ArgumentError(f"positions must have shape (T, J, 3), got {np.shape(positions)}")
    intr = camera if camera is not None else StereoCamera()
    keep = {k: getattr(intr, k) for k in ("width", "height", "fx", "fy", "cx", "cy", "baseline",
                                          "sigma_disparity")}
    # (looking_at's own `height` is the eye height: the intrinsics go in afterwards)
    front = StereoCamera.looking_at(P, joint_names, distance=distance).replace(**keep)
    flat = P.reshape(-1, 3)
    horiz = flat[:, [0, 2]]
    extent = float(np.ptp(horiz, axis=0).max())
    if visible_fraction(front, P, margin_px=2).min() >= 1.0:
        return front, {"mode": "front", "position": front.position.tolist(),
                       "target": (front.position + distance * front.rotation[:, 2]).tolist(),
                       "distance_m": float(distance), "path_extent_m": extent}
    # the path's principal horizontal direction, and the side the subject first faces
    centred = horiz - horiz.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    a = np.array([vt[0, 0], 0.0, vt[0, 1]])
    n = np.cross(a, _UP)
    _, forward, _ = subject_frame(P[0], joint_names)
    if n @ forward < 0:
        n = -n
    along, depth, height = flat @ a, flat @ n, flat[:, 1]
    centre = (0.5 * (along.min() + along.max()) * a + 0.5 * (depth.min() + depth.max()) * n
              + 0.5 * (height.min() + height.max()) * _UP)
    W = 0.5 * np.ptp(along) * (1 + 2 * margin)
    H = 0.5 * np.ptp(height) * (1 + 2 * margin)
    half_depth = 0.5 * np.ptp(depth)
    tan_h = (0.5 * keep["width"]) / keep["fx"]
    tan_v = (0.5 * keep["height"]) / keep["fy"]
    d = max(float(distance), half_depth + max(W / tan_h, H / tan_v))
    eye = centre + d * n
    cam = StereoCamera.from_look_at(eye, centre, **keep)
    return cam, {"mode": "side", "position": eye.tolist(), "target": centre.tolist(), "distance_m": d,
                 "path_extent_m": extent}
