"""Videos of a tracking run, as the paper's Figs. 3 and 5: points, estimate and truth per frame.

Each frame has two panels drawn orthographically: the view from the camera
(the image plane's horizontal axis and the world's up) and the view from the
side (the camera's viewing direction and up). The point cloud is grey, the
estimate's bones blue, the recorded end-effectors joined by the same bones
red. Frames go to a GIF (Pillow, always available) or an MP4 (needs the
``imageio-ffmpeg`` package, which carries its own ffmpeg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io._files import atomic_path
from ..errors import ArgumentError
from ._text import figure_text

__all__ = ["view_basis", "render_frames", "render_video"]


def view_basis(camera_centre, subject_centre):
    """Unit vectors (right, up, forward) of the camera's view, forward horizontal, metres-free."""
    up = np.array([0.0, 1.0, 0.0])
    f = np.asarray(subject_centre, float) - np.asarray(camera_centre, float)
    f[1] = 0.0
    n = np.linalg.norm(f)
    f = np.array([0.0, 0.0, -1.0]) if n < 1e-9 else f / n
    right = np.cross(f, up)
    return right, up, f


def _figure_frames(run, every: int = 1, max_points: int = 1500, dpi: int = 80):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = run.positions  # (T, J, 3)
    ee = list(run.end_effectors)
    bones = run.bones
    centre = pos[:, ee].reshape(-1, 3).mean(axis=0)
    right, up, fwd = view_basis(run.camera_centre, centre)
    everything = [pos.reshape(-1, 3)] + ([run.truth.reshape(-1, 3)] if run.truth is not None else [])
    allp = np.concatenate(everything)
    span_h = max(np.ptp(allp @ right), np.ptp(allp @ fwd)) / 2 + 0.3
    lo_y, hi_y = allp[:, 1].min() - 0.15, allp[:, 1].max() + 0.15
    mid_r, mid_f = (allp @ right).mean(), (allp @ fwd).mean()
    rng = np.random.default_rng(0)
    # truth is given at the end-effectors: bones between end-effectors only
    ee_index = {p: i for i, p in enumerate(ee)}
    truth_bones = [(ee_index[a], ee_index[b]) for a, b in bones if a in ee_index and b in ee_index]
    m = run.metrics
    fig, axes = plt.subplots(1, 2, figsize=(8, 4.6), dpi=dpi)
    for t in range(0, len(pos), every):
        for ax in axes:
            ax.cla()
        pts = run.points[t] if t < len(run.points) else np.zeros((0, 3))
        if len(pts) > max_points:
            pts = pts[rng.choice(len(pts), max_points, replace=False)]
        for ax, h, mid, name in ((axes[0], right, mid_r, "camera view"), (axes[1], fwd, mid_f, "side view")):
            ax.scatter(pts @ h, pts[:, 1], s=2, c="0.6", lw=0, label="points")
            for a, b in bones:
                ax.plot([pos[t, a] @ h, pos[t, b] @ h], [pos[t, a, 1], pos[t, b, 1]], color="tab:blue", lw=2.5)
            if run.truth is not None:
                tr = run.truth[t]
                for a, b in truth_bones:
                    ax.plot([tr[a] @ h, tr[b] @ h], [tr[a, 1], tr[b, 1]], color="tab:red", lw=1.2, ls="--")
            ax.set_xlim(mid - span_h, mid + span_h)
            ax.set_ylim(lo_y, hi_y)
            ax.set_aspect("equal")
            ax.set_title(name, fontsize=9)
            ax.tick_params(labelsize=7)
        err = ""
        if run.truth is not None:
            err = f" — error {100 * np.linalg.norm(pos[t, ee] - run.truth[t], axis=-1).mean():.1f} cm"
        fig.suptitle(f"{figure_text(m.get('clip', ''))}: {figure_text(m.get('prior', ''))} prior, "
                     f"{figure_text(m.get('particles', ''))} particles, "
                     f"frame {t}{err}\nblue: estimate, red dashed: recorded, grey: points", fontsize=9)
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        yield image
    plt.close(fig)


def render_frames(run, every: int = 1, **kw) -> list:
    """The video's frames as (H, W, 3) uint8 arrays, from a :class:`artrack.io.rundir.RunOutput`."""
    return list(_figure_frames(run, every, **kw))


def render_video(run, out, fps: float | None = None, every: int = 1, progress=None) -> Path:
    """Render a run to ``out`` (.gif or .mp4).

    ``run`` is the output directory of ``artrack track`` or the
    :class:`artrack.io.rundir.RunOutput` already read from it.
    """
    from ..io.rundir import RunOutput, load_run

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ArgumentError(f"the video must end in .gif or .mp4, got {out.name!r}")
    if int(every) < 1:
        raise ArgumentError(f"--every must be >= 1, got {every}")
    if not isinstance(run, RunOutput):
        run = load_run(run)
    rate = fps if fps is not None else 1.0 / (run.frame_time * every)
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ArgumentError("writing .mp4 needs the imageio-ffmpeg package (pip install 'artrack[video]'); "
                             "or write a .gif") from None
    import imageio.v2 as imageio

    from ..io.outputs import TAG

    with atomic_path(out) as tmp:  # marked as artrack's (a GIF comment, an MP4 comment tag): see io.outputs
        if suffix == ".gif":
            writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / rate, loop=0, comment=TAG.encode())
        else:
            writer = imageio.get_writer(tmp, fps=rate, codec="libx264", quality=7, macro_block_size=8,
                                        output_params=["-metadata", f"comment={TAG}"])
        try:
            for image in _figure_frames(run, every):
                writer.append_data(image)
                if progress is not None:
                    progress()
        finally:
            writer.close()
    return out
