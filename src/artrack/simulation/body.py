"""The simulated body the camera films, and the ray casting that finds what it sees.

A body that is not the tracker's skin: :func:`body_surface` dresses a pose in
capsules whose radii differ from the tracker's cylinder radii (×1.15 by
default), a sphere for the head and an ellipsoid for the torso, plus an
optional floor plane, so that the tracker is never judged against its own
model. :func:`cast_rays` intersects one ray a pixel with every primitive; the
nearest hit wins, which gives self-occlusion for free. World coordinates,
metres. Used by :mod:`artrack.simulation.sensor`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.humans import match_joint
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["BodySurface", "body_surface", "cast_rays", "subject_frame"]


# --------------------------------------------------------------------------- subject
def subject_frame(positions, joint_names=None):
    """The subject's centre (3,), facing direction (3,, horizontal unit) and chest height (m).

    Facing = cross(left − right, up) from the shoulders (else the hips) when
    ``joint_names`` identify them: with Y up and the person's left at +X, this
    is +Z, the direction the person looks. Without names the subject is
    assumed to face +Z. Chest height is 0.1 m below the shoulders, or 72 % of
    the way from the lowest to the highest point.
    """
    P = np.asarray(positions, float)
    if P.ndim == 3:
        P = P[0]
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0:
        raise ArgumentError(f"subject positions must have shape (J, 3) or (T, J, 3), got {np.shape(positions)}")
    up = np.array([0.0, 1.0, 0.0])
    lo, hi = P[:, 1].min(), P[:, 1].max()
    centre = P.mean(axis=0)
    forward, chest = None, lo + 0.72 * (hi - lo)
    if joint_names is not None:
        names = list(joint_names)
        for part in ("shoulder", "hip"):
            # the model's names, or a recording's (the aliases of humans.find_joint)
            left, right = match_joint(names, "l_" + part), match_joint(names, "r_" + part)
            if left is None or right is None or left == right:
                continue
            li, ri = names.index(left), names.index(right)
            f = np.cross(P[li] - P[ri], up)
            f[1] = 0.0
            if np.linalg.norm(f) > 1e-6:
                forward = f / np.linalg.norm(f)
                if part == "shoulder":
                    chest = 0.5 * (P[li, 1] + P[ri, 1]) - 0.1
                break
    if forward is None:
        forward = np.array([0.0, 0.0, 1.0])
    return centre, forward, float(chest)


@dataclass(frozen=True, eq=False)
class BodySurface:
    """Primitives that make up the simulated body (and the floor), world coordinates, metres.

    capsule_a, capsule_b (M, 3), capsule_r (M,); sphere_c (S, 3), sphere_r (S,);
    ellipsoid_c (E, 3), ellipsoid_R (E, 3, 3) (columns: principal axes),
    ellipsoid_s (E, 3) semi-axes; plane_p (P, 3) a point and plane_n (P, 3) the
    unit normal of each plane.
    """

    capsule_a: np.ndarray
    capsule_b: np.ndarray
    capsule_r: np.ndarray
    sphere_c: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sphere_r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ellipsoid_c: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ellipsoid_R: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))
    ellipsoid_s: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    plane_p: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    plane_n: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def body_bounds(self):
        """(lo (3,), hi (3,)) bounding box of the body primitives (planes excluded)."""
        los, his = [], []
        if len(self.capsule_r):
            r = self.capsule_r[:, None]
            los += [np.minimum(self.capsule_a, self.capsule_b) - r]
            his += [np.maximum(self.capsule_a, self.capsule_b) + r]
        if len(self.sphere_r):
            los += [self.sphere_c - self.sphere_r[:, None]]
            his += [self.sphere_c + self.sphere_r[:, None]]
        if len(self.ellipsoid_s):
            ext = np.abs(self.ellipsoid_R) @ self.ellipsoid_s[:, :, None]
            los += [self.ellipsoid_c - ext[..., 0]]
            his += [self.ellipsoid_c + ext[..., 0]]
        if not los:
            raise ArgumentError("the body surface has no primitives")
        return np.concatenate(los).min(axis=0), np.concatenate(his).max(axis=0)

    def with_floor(self, height: float) -> BodySurface:
        """A copy with a horizontal floor plane at world Y = ``height``."""
        return BodySurface(self.capsule_a, self.capsule_b, self.capsule_r, self.sphere_c, self.sphere_r,
                           self.ellipsoid_c, self.ellipsoid_R, self.ellipsoid_s,
                           np.concatenate([self.plane_p, [[0.0, height, 0.0]]]),
                           np.concatenate([self.plane_n, [[0.0, 1.0, 0.0]]]))


def _bone_kind(skeleton: Skeleton, b: int) -> str:
    p = skeleton.joint_names[skeleton.bones[b, 0]].lower()
    c = skeleton.joint_names[skeleton.bones[b, 1]].lower()
    if "head" in c and "end" not in c and "neck" in p:
        return "head"
    if "neck" in c and ("pelvis" in p or "hip" in p or "spine" in p or "root" in p):
        return "torso"
    return "limb"


def body_surface(skeleton: Skeleton, positions, radius_scale: float = 1.15, head_radius: float = 0.1,
                 torso: str = "ellipsoid", radii=None) -> BodySurface:
    """The simulated body of one pose: deliberately not the tracker's cylinders.

    Parameters
    ----------
    skeleton : Skeleton (its bones; radii default to ``skeleton.radii``)
    positions : (J, 3) point positions of the pose, metres
    radius_scale : capsule radius / tracker radius (1.15: the real body is 15 % thicker)
    head_radius : radius of the head sphere, metres, centred one radius above
        the neck along the neck→head bone
    torso : "ellipsoid" (a flattened ellipsoid over the pelvis→neck bone, as wide
        as the shoulders) or "capsule"
    """
    P = np.asarray(positions, float)
    if P.shape != (skeleton.n_joints, 3):
        raise ArgumentError(f"positions must have shape ({skeleton.n_joints}, 3), got {P.shape}")
    if torso not in ("ellipsoid", "capsule"):
        raise ArgumentError(f"torso must be 'ellipsoid' or 'capsule', got {torso!r}")
    r0 = np.asarray(skeleton.radii if radii is None else radii, float)
    ca, cb, cr, sc, sr, ec, eR, es = [], [], [], [], [], [], [], []
    _, forward, _ = subject_frame(P, skeleton.joint_names)
    for b, (i, j) in enumerate(skeleton.bones):
        a, e = P[i], P[j]
        kind = _bone_kind(skeleton, b)
        if kind == "head":
            d = e - a
            n = np.linalg.norm(d)
            d = d / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])
            sc.append(a + d * max(head_radius, n))
            sr.append(head_radius)
            ca.append(a), cb.append(a + d * 0.5 * head_radius), cr.append(0.055)  # the neck
        elif kind == "torso" and torso == "ellipsoid":
            axis = e - a
            L = np.linalg.norm(axis)
            u = axis / L
            side = np.cross(u, forward)
            if np.linalg.norm(side) < 1e-6:
                side = np.cross(u, [0.0, 0.0, 1.0])
            side /= np.linalg.norm(side)
            fwd = np.cross(side, u)
            ec.append(0.5 * (a + e))
            eR.append(np.stack([u, side, fwd], axis=1))
            es.append([0.55 * L, 1.25 * radius_scale * r0[b], 0.8 * radius_scale * r0[b]])
        else:
            rb = radius_scale * r0[b]
            if not skeleton.children[j]:
                # An extremity (wrist, ankle): end the capsule's round cap at the
                # point itself, as the tracker's cylinder ends there; there are
                # no hands or feet in either model.
                L = np.linalg.norm(e - a)
                e = a + (e - a) * max(L - rb, 0.5 * L) / L if L > 1e-9 else e
            ca.append(a), cb.append(e), cr.append(rb)

    def arr(x, shape):
        return np.array(x, float).reshape(shape)

    return BodySurface(arr(ca, (-1, 3)), arr(cb, (-1, 3)), arr(cr, (-1,)), arr(sc, (-1, 3)), arr(sr, (-1,)),
                       arr(ec, (-1, 3)), arr(eR, (-1, 3, 3)), arr(es, (-1, 3)))


# --------------------------------------------------------------------------- ray casting
def _sphere_t(o, d, c, r):
    """Nearest positive hit (n,) of rays o + t d with spheres (c (S,3), r (S,)); inf where none."""
    m = o - c[:, None, :]                                # (S, n, 3) with o broadcast
    a = np.sum(d * d, axis=-1)                            # (n,)
    b = np.sum(m * d, axis=-1)                            # (S, n)
    cc = np.sum(m * m, axis=-1) - (r ** 2)[:, None]
    disc = b * b - a * cc
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(disc)
        t = (-b - sq) / a
        t2 = (-b + sq) / a
    t = np.where(t > 1e-9, t, t2)  # camera inside a sphere: the far root
    t = np.where((disc >= 0) & (t > 1e-9), t, np.inf)
    return t.min(axis=0) if len(t) else np.full(d.shape[0], np.inf)


def _capsule_t(o, d, A, B, r):
    if len(r) == 0:
        return np.full(d.shape[0], np.inf)
    axis = B - A
    L = np.linalg.norm(axis, axis=1)
    u = axis / np.maximum(L, 1e-12)[:, None]
    m = o - A                                             # (M, 3)
    du = d @ u.T                                          # (n, M)
    mu = np.sum(m * u, axis=1)                            # (M,)
    dp = d[:, None, :] - du[..., None] * u[None]          # (n, M, 3)
    mp = m - mu[:, None] * u                              # (M, 3)
    a = np.sum(dp * dp, axis=-1)
    b = np.einsum("nmj,mj->nm", dp, mp)
    cc = np.sum(mp * mp, axis=-1) - r ** 2
    disc = b * b - a * cc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / a
    s = mu + t * du
    ok = (disc >= 0) & (a > 1e-15) & (t > 1e-9) & (s >= 0) & (s <= L)
    t = np.where(ok, t, np.inf).min(axis=1)
    caps = _sphere_t(o, d, np.concatenate([A, B]), np.concatenate([r, r]))
    return np.minimum(t, caps)


def _ellipsoid_t(o, d, c, R, s):
    out = np.full(d.shape[0], np.inf)
    for k in range(len(c)):
        # In the ellipsoid's scaled frame it is the unit sphere; t is unchanged.
        ol = ((o - c[k]) @ R[k]) / s[k]
        dl = (d @ R[k]) / s[k]
        out = np.minimum(out, _sphere_t(ol, dl, np.zeros((1, 3)), np.ones(1)))
    return out


def _plane_t(o, d, p, n):
    out = np.full(d.shape[0], np.inf)
    for k in range(len(p)):
        dn = d @ n[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.dot(p[k] - o, n[k]) / dn
        out = np.minimum(out, np.where((np.abs(dn) > 1e-12) & (t > 1e-9), t, np.inf))
    return out


def cast_rays(surface: BodySurface, origin, directions, chunk: int = 8192) -> np.ndarray:
    """Distance ``t`` (n,) along each ray ``origin + t·direction`` to the nearest surface; inf where none.

    The nearest hit over all primitives is what a camera sees: surfaces behind
    it are occluded and produce nothing.
    """
    o = np.asarray(origin, float)
    d = np.asarray(directions, float)
    out = np.empty(d.shape[0])
    for s in range(0, d.shape[0], chunk):
        dd = d[s:s + chunk]
        t = _capsule_t(o, dd, surface.capsule_a, surface.capsule_b, surface.capsule_r)
        if len(surface.sphere_r):
            t = np.minimum(t, _sphere_t(o, dd, surface.sphere_c, surface.sphere_r))
        t = np.minimum(t, _ellipsoid_t(o, dd, surface.ellipsoid_c, surface.ellipsoid_R, surface.ellipsoid_s))
        t = np.minimum(t, _plane_t(o, dd, surface.plane_p, surface.plane_n))
        out[s:s + chunk] = t
    return out
