"""``artrack bench``: the project's benchmarks (see :mod:`artrack.bench`)."""

from __future__ import annotations


import typer

from ._common import dumps, user_errors
from ._options import OUTPUT, RUN, option
from ..errors import ArgumentError


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench(
        section: list[str] | None = option(None, "--section", "-s", panel=RUN, metavar="NAME",
                                           show_default="every section available here",
                                           help="Run only this section (repeatable)."),
        json_output: bool = option(False, "--json", panel=OUTPUT,
                                   help="Print one JSON object keyed by section instead of tables."),
    ):
        """Measure the hot kernels against references and outside libraries, in one run."""
        from .. import bench as benchmarks

        with user_errors():
            names = list(section) if section else benchmarks.available()
            for name in names:
                if name not in benchmarks.SECTIONS:
                    raise ArgumentError(f"--section: unknown section {name!r}; choose from "
                                        f"{', '.join(benchmarks.SECTIONS)}")
            results = {}
            for name in names:
                if not json_output:
                    typer.echo(f"running {name} ...", err=True)
                results[name] = benchmarks.run_section(name)
        if json_output:
            typer.echo(dumps(results))
            return
        from rich.console import Console
        from rich.table import Table

        console = Console()
        for name, res in results.items():
            table = Table(title=f"bench: {name}", show_header=True)
            table.add_column("metric")
            table.add_column("value", justify="right")
            for k, v in res.items():
                table.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v))
            console.print(table)
