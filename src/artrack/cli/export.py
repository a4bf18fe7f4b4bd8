"""``artrack export``: a run's joint positions in the formats other tools read (CSV, JSON, C3D, TRC, BVH, RRD)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import user_errors
from ._text import PATH_LIMIT, safe
from ._options import OUTPUT, argument, choice_option, out_option, quiet_option


def register(app: typer.Typer) -> None:
    from ..io.export import FORMATS

    @app.command("export")
    def export(
        run_dir: Path = argument(..., help="Output directory of 'artrack track'."),
        out: Path = out_option(..., "The file to write (.csv, .json, .c3d, .trc, .bvh or .rrd)."),
        fmt: str | None = choice_option(FORMATS, None, "--format", panel=OUTPUT, show_default="from --out's suffix",
                                        help="csv, json (metres), c3d, trc (millimetres), bvh (the angles) or rrd "
                                             "(a Rerun recording). c3d needs the 'export' extra (ezc3d), rrd the "
                                             "'rerun' extra (rerun-sdk)."),
        quiet: bool = quiet_option("No closing line."),
    ):
        """Export a run's joint positions per frame, with names, times and units, to another tool's format."""
        with user_errors():
            from ..io.export import export_run, format_of

            kind = format_of(out, fmt)
            path = export_run(run_dir, out, kind)
        if not quiet:
            typer.echo(f"wrote {safe(path, PATH_LIMIT)} ({kind})")
