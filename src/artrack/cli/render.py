"""``artrack render``: a video of a tracking run (points, estimate, truth)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import ProgressBar, user_errors


def register(app: typer.Typer) -> None:
    @app.command("render")
    def render(
        run_dir: Path = typer.Argument(..., help="Output directory of 'artrack track'."),
        out: Path = typer.Option(..., "--out", "-o", help="video.gif or video.mp4"),
        fps: float | None = typer.Option(None, "--fps", help="Frames per second (default: the clip's)."),
        every: int = typer.Option(1, "--every", min=1, help="Draw every n-th frame."),
        quiet: bool = typer.Option(False, "--quiet", "-q"),
    ):
        """Render a run as the paper's Figs. 3 and 5: camera and side views per frame."""
        from ..viz.video import render_video

        with user_errors():
            from ..io.rundir import load_run
            run = load_run(run_dir)
            n = len(run.positions)
            with ProgressBar((n + every - 1) // every, "rendering", not quiet) as bar:
                path = render_video(run, out, fps=fps, every=every, progress=bar)
        if not quiet:
            typer.echo(f"wrote {path}")
