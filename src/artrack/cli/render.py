"""``artrack render``: a video of a tracking run (points, estimate, truth)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import ProgressBar, user_errors
from ._text import PATH_LIMIT, safe
from ._options import OUTPUT, argument, option, out_option, quiet_option


def register(app: typer.Typer) -> None:
    @app.command("render")
    def render(
        run_dir: Path = argument(..., help="Output directory of 'artrack track'."),
        out: Path = out_option(..., "The video: a .gif or .mp4 file."),
        fps: float | None = option(None, "--fps", min=0.1, max=1000.0, panel=OUTPUT, show_default="the clip's",
                                   help="Frames per second of the video."),
        every: int = option(1, "--every", min=1, max=10_000, panel=OUTPUT, help="Draw every n-th frame."),
        quiet: bool = quiet_option("No progress bar and no closing line."),
    ):
        """Render a run as the paper's Figs. 3 and 5: camera and side views per frame."""
        from ..viz.video import render_video

        with user_errors():
            from ..errors import ArgumentError
            from ..io.rundir import load_run
            from ._checks import check_writable_file

            if out.suffix.lower() not in (".gif", ".mp4"):
                raise ArgumentError(f"--out: the video must end in .gif or .mp4, got {out.name!r}")
            check_writable_file(out, [("the run folder", run_dir)])
            run = load_run(run_dir)
            n = len(run.positions)
            with ProgressBar((n + every - 1) // every, "rendering", not quiet) as bar:
                path = render_video(run, out, fps=fps, every=every, progress=bar)
        if not quiet:
            typer.echo(f"wrote {safe(path, PATH_LIMIT)}")
