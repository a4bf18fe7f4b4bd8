"""``artrack simulate`` and ``artrack show-frame``: the simulated stereo camera on a recording."""

from __future__ import annotations

from pathlib import Path

import typer

from . import _checks
from ._common import joint_map_option, read_motion, scale_units_option, user_errors
from ..errors import ArgumentError


def _setup(bvh: Path, joint_map: Path | None = None, scale_units: str | None = None):
    import numpy as np

    from ..core import humans
    from ..simulation.sensor import StereoCamera

    motion = read_motion(bvh, joint_map, scale_units)
    model = humans.tracking_skeleton(motion)
    truth = humans.ground_truth_positions(motion, model)
    camera = StereoCamera.looking_at(truth[0], model.joint_names)
    return motion, model, np.ascontiguousarray(truth), camera


def simulate(bvh: Path = typer.Argument(..., help="Motion-capture clip (BVH)."),
             frames: int = typer.Option(None, "--frames", "-T", help="Simulate the first T frames (default all)."),
             points: int = typer.Option(1000, "--points", "-K", help="Points kept a frame."),
             seed: int = typer.Option(0, "--seed", help="Random seed (the output depends only on it)."),
             method: str = typer.Option("random", "--subsample", help="'random' or 'voxel'."),
             out: Path = typer.Option(..., "--out", "-o", help="Output .npz (written whole or not at all)."),
             force: bool = typer.Option(False, "--force", help="Run even when the memory estimate exceeds what "
                                                               "the machine has."),
             joint_map: Path | None = joint_map_option(),
             scale_units: str | None = scale_units_option()):
    """Simulate the stereo camera's point clouds of a recording and write them as .npz."""
    with user_errors():
        from ..io import save_npz
        from ..simulation.sensor import simulate_sequence

        if points < 0:
            raise ArgumentError(f"--points must be non-negative, got {points}")
        if frames is not None and frames < 1:
            raise ArgumentError(f"--frames must be at least 1, got {frames}")
        _checks.check_npz_out(out)
        if points:
            _checks.check_track_memory(1, points, frames if frames is not None else _checks.bvh_frames(bvh), force)
        motion, model, truth, camera = _setup(bvh, joint_map, scale_units)
        T = len(truth) if frames is None else min(frames, len(truth))
        clouds = simulate_sequence(model, None, camera, seed, points, positions=truth[:T], method=method)
        save_npz(out, clouds, camera=camera, truth=truth[:T], truth_names=model.joint_names,
                 frame_time=motion.frame_time, source=str(bvh), seed=seed)
        typer.echo(f"wrote {T} frames, {sum(len(c) for c in clouds)} points, to {out}")


def show_frame(bvh: Path = typer.Argument(..., help="Motion-capture clip (BVH)."),
               frame: int = typer.Option(0, "--frame", "-f", help="Frame index."),
               points: int = typer.Option(1000, "--points", "-K"),
               seed: int = typer.Option(0, "--seed"),
               out: Path = typer.Option(..., "--out", "-o", help="Output image (.png)."),
               joint_map: Path | None = joint_map_option(),
               scale_units: str | None = scale_units_option()):
    """Draw one simulated frame: points, true skeleton and visible half-cylinders."""
    with user_errors():
        import numpy as np

        _checks.check_writable_file(out)
        from ..viz.frame import frame_figure
        from ..simulation.sensor import simulate_points_from_positions

        motion, model, truth, camera = _setup(bvh, joint_map, scale_units)
        if not 0 <= frame < len(truth):
            raise ArgumentError(f"--frame must be in [0, {len(truth) - 1}], got {frame}")
        rng = np.random.default_rng(seed)
        pts = simulate_points_from_positions(model, truth[frame], camera, rng, points)
        fig = frame_figure(model, truth[frame], pts, camera, title=f"{bvh.name} frame {frame}")
        from ..io._files import atomic_path

        with atomic_path(out) as tmp:  # keeps the suffix: matplotlib picks the format by it
            fig.savefig(tmp, dpi=100)
        typer.echo(f"wrote {out}")


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate)
    app.command("show-frame")(show_frame)
