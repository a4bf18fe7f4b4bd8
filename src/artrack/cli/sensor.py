"""``artrack simulate`` and ``artrack show-frame``: the simulated stereo camera on a recording."""

from __future__ import annotations

from pathlib import Path

import typer

from . import _checks
from ._common import read_motion, user_errors
from ._text import PATH_LIMIT, safe
from ._options import (INPUT, MAX_FRAMES, SENSOR, Subsample, argument, force_option, frames_option, joint_map_option,
                       option, out_option, parsed_by, scale_units_option, sensor_seed_option, sim_points_option)
from ..errors import ArgumentError
from ..simulation.rig import MAX_CAMERAS, check_cameras


def cameras_option():
    """``--cameras auto|N``: how many simulated cameras film a BVH clip (:func:`artrack.simulation.rig.place_cameras`;
    the Python API's ``cameras=``, default "auto"); checked as it is parsed, naming the option."""
    return option("auto", "--cameras", panel=SENSOR, metavar="auto|N",
                  callback=parsed_by(check_cameras, errors=(ArgumentError,)),
                  help="Simulated cameras: auto (one when it sees the whole motion within a depth camera's "
                       f"4.5 m range, else as many along the path as it needs, their clouds fused) or N (1 to "
                       f"{MAX_CAMERAS}).")


def say_cameras(placement) -> None:
    """One line a simulated camera: where it stands and how far it is from the subject."""
    from ..simulation.rig import describe_cameras

    for line in describe_cameras(placement or {}):
        typer.echo(line)


def _setup(bvh: Path, joint_map: Path | None = None, scale_units: str | None = None):
    import numpy as np

    from ..core import humans
    from ..simulation.sensor import StereoCamera

    motion = read_motion(bvh, joint_map, scale_units)
    model = humans.tracking_skeleton(motion)
    truth = humans.ground_truth_positions(motion, model)
    camera = StereoCamera.looking_at(truth[0], model.joint_names)
    return motion, model, np.ascontiguousarray(truth), camera


def simulate(bvh: Path = argument(..., help="Motion-capture clip (BVH)."),
             frames: int | None = frames_option(None, "Simulate the first T frames.", min=1,
                                                show_default="the whole clip"),
             joint_map: Path | None = joint_map_option(),
             scale_units: str | None = scale_units_option(),
             sim_points: int = sim_points_option(),
             method: Subsample = option("random", "--subsample", panel=SENSOR,
                                        help="How a frame's points are thinned to K: random (a uniform subset) or "
                                             "voxel (voxel centroids)."),
             out: Path = out_option(..., "Output .npz (written whole or not at all)."),
             sensor_seed: int = sensor_seed_option("Seed of the simulated camera (the output depends only on it)."),
             cameras: str = cameras_option(),
             force: bool = force_option()):
    """Simulate the stereo camera's point clouds of a recording and write them as .npz (several cameras' clouds
    fused, with no single camera, where one cannot film the whole motion)."""
    with user_errors():
        from ..io import save_npz
        from ..simulation.rig import film, place_cameras

        from ..io.outputs import TAG, inputs_of

        _checks.check_npz_out(out, inputs_of(**{"the clip": bvh, "--joint-map": joint_map}))
        _checks.check_track_memory(1, sim_points, frames if frames is not None else _checks.bvh_frames(bvh), force)
        motion, model, truth, _ = _setup(bvh, joint_map, scale_units)
        T = len(truth) if frames is None else min(frames, len(truth))
        rig, placement = place_cameras(truth[:T], model.joint_names, cameras=check_cameras(cameras))
        within = placement["sensor_range_m"] if placement["range_limited"] else None
        clouds = film(model, truth[:T], rig, sensor_seed, sim_points, within=within, method=method)
        # several cameras: no single camera centre (a reader takes the full skin); where they stand in meta
        extra = {} if len(rig) == 1 else {"camera_placement": placement, "cameras": [c.to_dict() for c in rig]}
        save_npz(out, clouds, camera=rig[0] if len(rig) == 1 else None, truth=truth[:T],
                 truth_names=model.joint_names, frame_time=motion.frame_time, source=str(bvh), seed=sensor_seed,
                 generator=TAG, **extra)
        typer.echo(f"wrote {T} frames, {sum(len(c) for c in clouds)} points, to {safe(out, PATH_LIMIT)}")
        say_cameras(placement)


def show_frame(bvh: Path = argument(..., help="Motion-capture clip (BVH)."),
               frame: int = option(0, "--frame", "-f", min=0, max=MAX_FRAMES, panel=INPUT,
                                   help="The frame to draw."),
               joint_map: Path | None = joint_map_option(),
               scale_units: str | None = scale_units_option(),
               sim_points: int = sim_points_option(),
               out: Path = out_option(..., "Output image (.png)."),
               sensor_seed: int = sensor_seed_option()):
    """Draw one simulated frame: points, true skeleton and visible half-cylinders."""
    with user_errors():
        import numpy as np

        from ..io.outputs import inputs_of

        _checks.check_writable_file(out, inputs_of(**{"the clip": bvh, "--joint-map": joint_map}))
        from ..viz.frame import frame_figure
        from ..simulation.sensor import simulate_points_from_positions

        motion, model, truth, camera = _setup(bvh, joint_map, scale_units)
        if not 0 <= frame < len(truth):
            raise ArgumentError(f"--frame must be in [0, {len(truth) - 1}], got {frame}")
        rng = np.random.default_rng(sensor_seed)
        pts = simulate_points_from_positions(model, truth[frame], camera, rng, sim_points)
        fig = frame_figure(model, truth[frame], pts, camera, title=f"{bvh.name} frame {frame}")
        from ..io._files import atomic_path
        from ..io.outputs import figure_metadata

        with atomic_path(out) as tmp:  # keeps the suffix: matplotlib picks the format by it
            fig.savefig(tmp, dpi=100, metadata=figure_metadata(out))
        typer.echo(f"wrote {safe(out, PATH_LIMIT)}")


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate)
    app.command("show-frame")(show_frame)
