"""The ``show-frame`` figure: one simulated frame, seen from the camera and from the side.

Left: the image plane of the camera (pixels), the recorded points coloured by
depth, the true skeleton and the visible half of every bone's skin cylinder
(the half facing the camera, see :mod:`artrack.observation.likelihood`). Right: the same
from the side (world Z horizontal, Y up), where the half-cylinders show as the
front halves only.
"""

from __future__ import annotations

import numpy as np

from ._text import figure_text


def half_cylinder_samples(a, e, radius, camera_centre, n_along: int = 6, n_around: int = 9) -> np.ndarray:
    """Points (n_along·n_around, 3) on the visible half-shell of the bone a→e (metres)."""
    a, e, c = (np.asarray(v, float) for v in (a, e, camera_centre))
    axis = e - a
    L = np.linalg.norm(axis)
    if L < 1e-12:
        return np.zeros((0, 3))
    u = axis / L
    v = (c - a) - np.dot(c - a, u) * u
    if np.linalg.norm(v) < 1e-12:
        v = np.cross(u, [1.0, 0, 0]) if abs(u[0]) < 0.9 else np.cross(u, [0, 1.0, 0])
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    s = np.linspace(0, L, n_along)[:, None]
    phi = np.linspace(-np.pi / 2, np.pi / 2, n_around)[None, :]
    pts = a + s[..., None] * u + radius * (np.cos(phi)[..., None] * v + np.sin(phi)[..., None] * w)
    return pts.reshape(-1, 3)


def frame_figure(skeleton, positions, points, camera, title: str = ""):
    """A matplotlib Figure of one frame.

    skeleton : Skeleton (bones and radii of the tracker's skin)
    positions : (J, 3) true positions of its points, metres
    points : (K, 3) the recorded points, metres
    camera : StereoCamera
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = np.asarray(positions, float)
    Z = np.asarray(points, float).reshape(-1, 3)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 5.5))
    uvz = camera.project(Z) if len(Z) else np.zeros((0, 3))
    sc = ax0.scatter(uvz[:, 0], uvz[:, 1], c=uvz[:, 2], s=4, cmap="viridis")
    ax1.scatter(Z[:, 2], Z[:, 1], c=uvz[:, 2], s=4, cmap="viridis")
    for b, (i, j) in enumerate(skeleton.bones):
        skin = half_cylinder_samples(P[i], P[j], skeleton.radii[b], camera.centre)
        if len(skin):
            suv = camera.project(skin)
            ax0.plot(suv[:, 0], suv[:, 1], ".", color="tab:orange", ms=2, alpha=0.5)
            ax1.plot(skin[:, 2], skin[:, 1], ".", color="tab:orange", ms=2, alpha=0.5)
        seg = camera.project(P[[i, j]])
        ax0.plot(seg[:, 0], seg[:, 1], "-", color="tab:red", lw=2)
        ax1.plot(P[[i, j], 2], P[[i, j], 1], "-", color="tab:red", lw=2)
    ax0.set_xlim(0, camera.width)
    ax0.set_ylim(camera.height, 0)
    ax0.set_aspect("equal")
    ax0.set_title("camera view (pixels)")
    ax0.set_xlabel("u")
    ax0.set_ylabel("v")
    ax1.plot([camera.centre[2]], [camera.centre[1]], "k^", ms=8, label="camera")
    ax1.set_aspect("equal")
    ax1.set_title("side view (world)")
    ax1.set_xlabel("Z (m)")
    ax1.set_ylabel("Y (m)")
    ax1.legend(loc="upper right")
    fig.colorbar(sc, ax=[ax0, ax1], label="depth (m)", shrink=0.8)
    if title:
        fig.suptitle(figure_text(title, None))  # the caller's title holds the clip's name
    return fig
