"""A simulated consumer stereo camera: from a true pose to the point cloud it would record.

The paper (Sec. 4–5) tracks a person from the dense point clouds of one stereo
camera (a Point Grey Bumblebee2). This module produces such clouds from
motion capture, so that the tracker can be judged against the recording:

1. **Camera.** A pinhole :class:`StereoCamera` (OpenCV axes: x right, y down,
   z forward). The default is a Bumblebee2-class camera: 12 cm baseline, a
   3.8 mm lens on 7.4 µm pixels (f ≈ 513 px at 640×480) with the images
   downsampled by 2 to 320×240 (f ≈ 257 px), as consumer stereo pipelines do to
   keep the matching fast. :meth:`StereoCamera.looking_at` places it 3 m in
   front of the subject at chest height, facing it.
2. **A body that is not the tracker's skin.** :func:`body_surface` dresses the
   skeleton in capsules whose radii differ from the tracker's cylinder radii
   (×1.15 by default), a sphere for the head and an ellipsoid for the torso, so
   the tracker is never judged against its own model. An optional floor plane.
3. **Ray casting.** One ray a pixel; the nearest hit wins, which gives
   self-occlusion for free (a hand in front of the chest hides the chest).
4. **Stereo noise.** Depth noise grows with the square of the depth:
   ``σ_z = z² σ_d / (f B)`` with ``σ_d`` the disparity noise in (downsampled)
   pixels; each point moves along its pixel's ray.
5. **Imperfections.** Pixel drop-outs (a fraction of pixels give nothing),
   outliers (a fraction of the points replaced by uniform points in the crop
   box), the floor removed by a crop box around the subject.
6. **Subsampling** to K points (default 1000): random, or one point per cell of
   a voxel grid whose size is chosen to leave about K cells.

Everything is deterministic given the ``numpy.random.Generator`` (or seed).
Units: metres. To save time only the pixels of the subject's bounding rectangle
in the image (plus a margin) are cast; floor pixels outside it would be
cropped anyway.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .body import BodySurface, body_surface, cast_rays, subject_frame

__all__ = [
    "StereoCamera",
    "BodySurface",
    "body_surface",
    "cast_rays",
    "depth_noise_sigma",
    "default_crop_box",
    "subject_frame",
    "simulate_points",
    "simulate_points_from_positions",
    "simulate_sequence",
    "render_points",
    "subsample",
]

#: Bumblebee2-class: 3.8 mm lens, 7.4 µm pixels -> f = 513.5 px at 640×480.
_F_FULL = 3.8e-3 / 7.4e-6


def _look_rotation(forward, up_hint) -> np.ndarray:
    """World-from-camera rotation (columns: camera x right, y down, z forward in world)."""
    z = np.asarray(forward, float)
    z = z / np.linalg.norm(z)
    up = np.asarray(up_hint, float)
    x = np.cross(z, up)  # image right = forward × up
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, np.array([0.0, 0.0, 1.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass(frozen=True, eq=False)
class StereoCamera:
    """A calibrated stereo pair, described by its left (reference) camera.

    Attributes
    ----------
    width, height : int — image size in pixels (after downsampling)
    fx, fy, cx, cy : float — pinhole intrinsics in pixels
    baseline : float — distance between the two camera centres, metres
    sigma_disparity : float — disparity noise σ_d in pixels
    rotation : (3, 3) — world-from-camera rotation (columns are the camera's
        x right, y down, z forward axes in world coordinates)
    position : (3,) — the camera centre in world coordinates, metres
    """

    width: int = 320
    height: int = 240
    fx: float = _F_FULL / 2
    fy: float = _F_FULL / 2
    cx: float = 159.5
    cy: float = 119.5
    baseline: float = 0.12
    sigma_disparity: float = 0.05
    rotation: np.ndarray = field(default_factory=lambda: _look_rotation((0, 0, -1), (0, 1, 0)))
    position: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.2, 3.0]))

    def __post_init__(self):
        R = np.array(self.rotation, dtype=float).reshape(3, 3)
        p = np.array(self.position, dtype=float).reshape(3)
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ArgumentError("camera rotation must be a proper rotation matrix")
        if not np.all(np.isfinite(p)):
            raise ArgumentError("camera position must be finite")
        for name in ("width", "height"):
            if int(getattr(self, name)) < 1:
                raise ArgumentError(f"camera {name} must be a positive number of pixels")
        for name in ("fx", "fy", "baseline"):
            if not getattr(self, name) > 0:
                raise ArgumentError(f"camera {name} must be positive, got {getattr(self, name)}")
        if not self.sigma_disparity >= 0:
            raise ArgumentError("sigma_disparity must be non-negative")
        R.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    # ---------------------------------------------------------------- constructors
    @classmethod
    def bumblebee2(cls, downsample: int = 2, **kw) -> StereoCamera:
        """A Bumblebee2-class camera, its 640×480 images downsampled by ``downsample``."""
        if downsample < 1:
            raise ArgumentError("downsample must be at least 1")
        w, h = 640 // downsample, 480 // downsample
        f = _F_FULL / downsample
        return cls(width=w, height=h, fx=f, fy=f, cx=(w - 1) / 2, cy=(h - 1) / 2, **kw)

    @classmethod
    def from_look_at(cls, eye, target, up=(0.0, 1.0, 0.0), **kw) -> StereoCamera:
        """A camera at ``eye`` looking at ``target`` with ``up`` pointing up in the image."""
        eye = np.asarray(eye, float)
        return cls(rotation=_look_rotation(np.asarray(target, float) - eye, up), position=eye, **kw)

    @classmethod
    def looking_at(cls, subject_positions, joint_names=None, distance: float = 3.0, height=None,
                   **kw) -> StereoCamera:
        """Place the camera ``distance`` m in front of the subject at chest height, facing it.

        ``subject_positions`` (J, 3) or (T, J, 3) metres (the first frame is used);
        ``joint_names`` lets the subject's facing direction be found from its
        shoulders or hips (see :func:`subject_frame`). ``height`` overrides the
        chest height (m, world Y).
        """
        centre, forward, chest = subject_frame(subject_positions, joint_names)
        eye_h = chest if height is None else float(height)
        eye = np.array([centre[0], eye_h, centre[2]]) + distance * forward
        target = np.array([centre[0], eye_h, centre[2]])
        return cls.from_look_at(eye, target, **kw)

    def replace(self, **changes) -> StereoCamera:
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        fields.update(changes)
        return StereoCamera(**fields)

    # ---------------------------------------------------------------- geometry
    @property
    def centre(self) -> np.ndarray:
        """(3,) the (left) camera centre in world coordinates, metres."""
        return self.position

    @property
    def intrinsics(self) -> np.ndarray:
        """(3, 3) the pinhole matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def to_camera(self, points) -> np.ndarray:
        """World points (..., 3) -> camera coordinates (..., 3)."""
        return (np.asarray(points, float) - self.position) @ self.rotation

    def to_world(self, points_cam) -> np.ndarray:
        return np.asarray(points_cam, float) @ self.rotation.T + self.position

    def project(self, points) -> np.ndarray:
        """World points (K, 3) -> (K, 3) of pixel u, pixel v and depth z (m)."""
        pc = self.to_camera(points)
        z = pc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * pc[..., 0] / z + self.cx
            v = self.fy * pc[..., 1] / z + self.cy
        return np.stack([u, v, z], axis=-1)

    def rays(self, u, v) -> np.ndarray:
        """World directions (n, 3) of pixels (u, v), scaled to unit camera depth."""
        d = np.stack([(np.asarray(u, float) - self.cx) / self.fx, (np.asarray(v, float) - self.cy) / self.fy,
                      np.ones(np.shape(u))], axis=-1)
        return d @ self.rotation.T

    def depth_sigma(self, z) -> np.ndarray:
        """Stereo depth noise σ_z = z² σ_d / (f B) at depth ``z`` (m)."""
        return depth_noise_sigma(z, self.fx, self.baseline, self.sigma_disparity)

    @property
    def depth_noise(self) -> float:
        """κ = σ_d / (f B) (1/m): the depth noise is σ_z = κ z² (the likelihood's ``depth_noise``)."""
        return float(self.depth_sigma(1.0))

    # ---------------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        return dict(width=self.width, height=self.height, fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy,
                    baseline=self.baseline, sigma_disparity=self.sigma_disparity,
                    rotation=self.rotation.tolist(), position=self.position.tolist())

    @classmethod
    def from_dict(cls, d: dict) -> StereoCamera:
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise ArgumentError(f"unknown camera fields {sorted(unknown)}")
        return cls(**d)


def depth_noise_sigma(z, focal_px: float, baseline: float, sigma_disparity: float):
    """σ_z = z² σ_d / (f B): depth noise (m) of a stereo pair at depth ``z`` (m)."""
    return np.asarray(z, float) ** 2 * sigma_disparity / (focal_px * baseline)


# --------------------------------------------------------------------------- the pipeline
def default_crop_box(surface: BodySurface, floor_height=None, margin: float = 0.25, floor_clearance=0.03):
    """(lo (3,), hi (3,)) box around the body, its bottom ``floor_clearance`` m above the floor."""
    lo, hi = surface.body_bounds()
    lo, hi = lo - margin, hi + margin
    if floor_height is not None:
        lo[1] = floor_height + floor_clearance
    return lo, hi


def _image_roi(camera: StereoCamera, lo, hi, margin_px: int = 4):
    """Pixel rectangle covering the projection of the box (lo, hi); the whole image if it straddles the camera."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uvz = camera.project(corners)
    if np.any(uvz[:, 2] <= 1e-6):
        return 0, camera.width, 0, camera.height
    u0 = int(max(0, math.floor(uvz[:, 0].min()) - margin_px))
    u1 = int(min(camera.width, math.ceil(uvz[:, 0].max()) + margin_px + 1))
    v0 = int(max(0, math.floor(uvz[:, 1].min()) - margin_px))
    v1 = int(min(camera.height, math.ceil(uvz[:, 1].max()) + margin_px + 1))
    return u0, max(u0, u1), v0, max(v0, v1)


def render_points(surface: BodySurface, camera: StereoCamera, rng: np.random.Generator, dropout: float = 0.05,
                  noise: bool = True, roi_box=None) -> np.ndarray:
    """All points (n, 3) the camera measures of ``surface``: ray cast, drop-outs, stereo noise, world metres."""
    if not 0.0 <= dropout < 1.0:
        raise ArgumentError(f"dropout must be in [0, 1), got {dropout}")
    lo, hi = surface.body_bounds() if roi_box is None else roi_box
    u0, u1, v0, v1 = _image_roi(camera, np.asarray(lo) - 0.05, np.asarray(hi) + 0.05)
    uu, vv = np.meshgrid(np.arange(u0, u1), np.arange(v0, v1))
    d = camera.rays(uu.ravel(), vv.ravel())
    keep = rng.random(d.shape[0]) >= dropout
    d = d[keep]
    z = cast_rays(surface, camera.centre, d)   # directions have unit camera depth, so t is the depth
    hit = np.isfinite(z)
    z, d = z[hit], d[hit]
    if noise and camera.sigma_disparity > 0:
        z = z + rng.normal(size=z.shape) * camera.depth_sigma(z)
    return camera.centre + z[:, None] * d


def subsample(points, n_points: int, rng: np.random.Generator, method: str = "random") -> np.ndarray:
    """Keep at most ``n_points`` of ``points`` (n, 3).

    "random": a uniform random subset, in random order. "voxel": the centroid of
    every occupied cell of a voxel grid whose cell size is tuned (bisection on
    its logarithm) to leave about ``n_points`` cells, then a random subset if
    still over.
    """
    P = np.asarray(points, float)
    if n_points < 0:
        raise ArgumentError(f"n_points must be non-negative, got {n_points}")
    if method not in ("random", "voxel"):
        raise ArgumentError(f"subsample method must be 'random' or 'voxel', got {method!r}")
    if method == "voxel" and len(P) > n_points > 0:
        lo = P.min(axis=0)
        a, b = 1e-4, float(np.max(P.max(axis=0) - lo)) + 1e-3

        def voxels(h):
            keys = np.floor((P - lo) / h).astype(np.int64)
            _, inv = np.unique(keys, axis=0, return_inverse=True)
            return inv.reshape(-1)

        for _ in range(30):
            h = math.sqrt(a * b)
            if voxels(h).max() + 1 > n_points:
                a = h
            else:
                b = h
        inv = voxels(b)
        n = inv.max() + 1
        cnt = np.bincount(inv, minlength=n)[:, None]
        P = np.stack([np.bincount(inv, weights=P[:, j], minlength=n) for j in range(3)], axis=1) / cnt
    if len(P) > n_points:
        P = P[rng.choice(len(P), size=n_points, replace=False)]
    else:
        P = P[rng.permutation(len(P))]
    return P


def simulate_points(skeleton: Skeleton, theta, camera: StereoCamera, rng: np.random.Generator,
                    n_points: int = 1000, **kw) -> np.ndarray:
    """The point cloud (K, 3) the stereo camera records of ``skeleton`` in pose ``theta`` (D,).

    Forward kinematics, then :func:`simulate_points_from_positions` (which
    documents the keywords).
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    th, _ = skeleton.check_theta(theta)
    if th.shape[0] != 1:
        raise ArgumentError(f"simulate_points takes one pose (D,), got {np.shape(theta)}")
    pos = forward_kinematics(skeleton, th)[0]
    return simulate_points_from_positions(skeleton, pos, camera, rng, n_points, **kw)


def simulate_points_from_positions(skeleton: Skeleton, positions, camera: StereoCamera,
                                   rng: np.random.Generator, n_points: int = 1000, *, dropout: float = 0.05,
                                   outliers: float = 0.01, floor: bool = True, floor_height=None, crop="auto",
                                   method: str = "random", radius_scale: float = 1.15, torso: str = "ellipsoid",
                                   noise: bool = True) -> np.ndarray:
    """The point cloud (K, 3) of a body whose points (J, 3) sit at ``positions`` (metres).

    Use it with recorded positions (e.g. the motion-capture joints the model's
    points stand for), so the simulated body need not be a pose of the model.

    Parameters
    ----------
    rng : numpy.random.Generator (all randomness comes from it)
    n_points : K, the number of points kept (fewer if fewer are seen)
    dropout : fraction of pixels that give no depth
    outliers : fraction of the kept points replaced by uniform points in the crop box
    floor : add a floor plane at ``floor_height`` (default: 2 cm below the lowest
        body primitive, clipped to ≤ 0 — recordings stand on Y = 0)
    crop : "auto" (a box 25 cm around the body, its bottom 3 cm above the floor:
        this removes the floor), ``None`` (no crop), or ``(lo (3,), hi (3,))``
    method : subsampling, "random" or "voxel" (see :func:`subsample`)
    radius_scale, torso : the body's shape (see :func:`body_surface`)
    noise : add stereo depth noise
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    if not 0.0 <= outliers < 1.0:
        raise ArgumentError(f"outliers must be in [0, 1), got {outliers}")
    pos = np.asarray(positions, float)
    if pos.shape != (skeleton.n_joints, 3) or not np.all(np.isfinite(pos)):
        raise ArgumentError(f"positions must be finite with shape ({skeleton.n_joints}, 3), got {pos.shape}")
    surf = body_surface(skeleton, pos, radius_scale=radius_scale, torso=torso)
    lo_b, hi_b = surf.body_bounds()
    if floor:
        if floor_height is None:
            floor_height = min(0.0, float(lo_b[1]) - 0.02)
        surf = surf.with_floor(floor_height)
    if isinstance(crop, str):
        if crop != "auto":
            raise ArgumentError(f"crop must be 'auto', None or (lo, hi), got {crop!r}")
        box = default_crop_box(surf, floor_height if floor else None)
    elif crop is None:
        box = None
    else:
        box = (np.asarray(crop[0], float).reshape(3), np.asarray(crop[1], float).reshape(3))
    roi = default_crop_box(surf)  # where the body can be seen: the box without its floor cut
    pts = render_points(surf, camera, rng, dropout=dropout, noise=noise, roi_box=roi)
    if box is not None:
        inside = np.all((pts >= box[0]) & (pts <= box[1]), axis=1)
        pts = pts[inside]
    pts = subsample(pts, n_points, rng, method)
    n_out = int(round(outliers * len(pts)))
    if n_out:
        lo, hi = box if box is not None else roi
        idx = rng.choice(len(pts), size=n_out, replace=False)
        pts[idx] = lo + rng.random((n_out, 3)) * (hi - lo)
    return pts


def simulate_sequence(skeleton: Skeleton, thetas, camera: StereoCamera, rng=0, n_points: int = 1000, *,
                      positions=None, **kw) -> list:
    """Point clouds of a sequence: a list of T arrays (K_t, 3).

    Give poses ``thetas`` (T, D), or ``thetas=None`` and ``positions`` (T, J, 3)
    (recorded positions of the skeleton's points). ``rng`` is a seed (int or
    SeedSequence) or a Generator; each frame gets its own stream from
    ``SeedSequence.spawn``, so frame t does not depend on the frames before it.
    Keywords go to :func:`simulate_points_from_positions`.
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    if thetas is not None:
        th, _ = skeleton.check_theta(thetas, "thetas")
        pos = forward_kinematics(skeleton, th)
    elif positions is not None:
        pos = np.asarray(positions, float)
        if pos.ndim != 3 or pos.shape[1:] != (skeleton.n_joints, 3):
            raise ArgumentError(f"positions must have shape (T, {skeleton.n_joints}, 3), got {pos.shape}")
    else:
        raise ArgumentError("give thetas or positions")
    if isinstance(rng, np.random.Generator):
        seq = np.random.SeedSequence(int(rng.integers(2 ** 63)))
    elif isinstance(rng, np.random.SeedSequence):
        seq = rng
    else:
        seq = np.random.SeedSequence(rng)
    gens = [np.random.default_rng(s) for s in seq.spawn(len(pos))]
    return [simulate_points_from_positions(skeleton, pos[t], camera, gens[t], n_points, **kw)
            for t in range(len(pos))]
