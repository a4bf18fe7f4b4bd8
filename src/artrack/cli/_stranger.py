"""``artrack track --points FILE`` without ``--init``: start from the clouds alone, then track."""

from __future__ import annotations

import warnings
from pathlib import Path


def camera_centre_of(seq):
    """The sequence's camera centre (3,) metres, or None when no single viewpoint is known.

    From the ``.npz``'s ``camera`` entry (``artrack simulate`` writes it), or a
    ``camera_centre`` entry of its metadata (``save_npz(..., camera_centre=...)``),
    or a depth-image folder (its points are in the camera's frame unless
    ``intrinsics.json`` gives the camera's ``position``).
    """
    import numpy as np

    if seq.camera_centre is not None:
        return seq.camera_centre
    c = (seq.meta or {}).get("camera_centre")
    if c is not None:
        return np.asarray(c, float).reshape(3)
    src = Path(str(seq.source or ""))
    if src.is_dir() and (src / "intrinsics.json").is_file():
        import json

        intr = json.loads((src / "intrinsics.json").read_text())
        return np.asarray(intr.get("position", (0.0, 0.0, 0.0)), float).reshape(3)
    return None


def track_stranger(points_path: Path, frames, config, seed: int, skin: str, max_points, up, out: Path,
                   quiet: bool, progress_factory, *, fit_from=None, depth_noise: float | None = None, crop=None,
                   fps: float | None = None, person="largest"):
    """Load, initialise, track and save; returns the result (its metrics hold the initialisation).

    The prior is ``config``'s (by default the bundled two regimes, standing or moving, chosen from the
    clouds, each with its dynamics), or learned from ``fit_from`` (a Motion: the paper's random walk);
    ``config.library == "clip"`` has no clip to learn from here.
    """
    from ..errors import ArgumentError
    from ._text import MESSAGE_LIMIT, console, markup_safe

    if config.library == "clip":
        raise ArgumentError("--learn-from-clip needs --init BVH: a stranger's clouds come with no clip to learn "
                            "from (the bundled prior library is used; --fit-from CLIP learns from another clip)")
    learn_from = None
    if fit_from is not None:
        from ..tracking.clip import prepare_clip

        learn_from = prepare_clip(fit_from, simulate=False)

    from ..tracking.likelihood_settings import sequence_depth_noise
    from ..tracking.points import track_points
    from ..io.pointclouds import load_point_clouds
    from ..io.rundir import save_run

    seq = load_point_clouds(points_path, crop=crop, fps=fps)  # --crop, --fps
    clouds = seq.frames[:frames] if frames is not None else seq.frames
    truth = None
    if seq.truth is not None:
        truth = None  # the file's truth names recorded joints, not the stranger model's points: not compared
    name = Path(str(points_path)).stem
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with progress_factory(len(clouds) - 1, f"tracking {name}") as bar:
            result, clip, init = track_points(clouds, config=config, seed=seed, skin=skin,
                                              camera_centre=camera_centre_of(seq), up=up, max_points=max_points,
                                              truth=truth, name=name, source=str(points_path),
                                              frame_time=seq.frame_time, learn_from=learn_from, progress=bar,
                                              depth_noise=sequence_depth_noise(seq) if depth_noise is None
                                              else depth_noise, person=person)
    from ._config import config_extras
    save_run(out, result, clip, extras=config_extras())
    err = console(stderr=True)
    for w in caught:  # a warning may name the file, or carry its text: printed as text, never as markup
        err.print(f"warning: {markup_safe(w.message, MESSAGE_LIMIT)}")
    if not quiet:
        m = result.metrics["initialisation"]
        console().print(f"initialised: height {m['height_m']:.2f} m (measured {m['measured_height_m']:.2f}), "
                        f"heading {m['heading_deg']:.0f}°, up axis {m['up_axis']} ({m['up_source']}), "
                        f"skin {result.metrics['skin']}, {m['seconds']:.1f} s")
    return result
