"""``artrack study``: the fair comparison of the priors across regimes (a set of resumable sweeps)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import user_errors
from .sweep import _Reporter, _clips, _float_list, _int_list
from ..errors import ArgumentError


def register(app: typer.Typer) -> None:
    @app.command("study")
    def study(
        bvh: list[str] = typer.Argument(..., metavar="BVH...", help="Clips (at least two, or give --train)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder: one sweep a regime, and study.md."),
        regimes: str | None = typer.Option(None, "--regimes",
                                           help="Comma-separated regimes (default: all of baseline, points-300, "
                                                "points-100, depth-x3, occluded, 15hz)."),
        priors: str = typer.Option("angular,projected,tangent", "--priors", help="Comma-separated priors."),
        particles: str = typer.Option("50,250", "--particles", help="Comma-separated particle counts."),
        trials: int = typer.Option(2, "--trials", help="Trials per clip, prior and particle count."),
        frames: int | None = typer.Option(None, "--frames", help="Frames from the start of each clip."),
        seed: int = typer.Option(0, "--seed", help="Root seed of the runs."),
        sensor_seed: int = typer.Option(0, "--sensor-seed", help="Seed of the simulated camera."),
        ground_truth: str = typer.Option("recorded", "--ground-truth", help="'recorded' or 'pf'."),
        gt_particles: int = typer.Option(10000, "--gt-particles", help="Particles of the pseudo-ground-truth."),
        train: list[str] | None = typer.Option(None, "--train", help="BVH clips to train on (repeatable; "
                                                  "default: each clip is trained on the others)."),
        std_factors: str | None = typer.Option(None, "--std-factors", help="Sensitivity factors, e.g. 0.5,1,2."),
        scheduler: str | None = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler."),
        workers: int | None = typer.Option(None, "--workers", help="LocalCluster workers (default: one a core)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress output."),
    ):
        """Run the fair comparison in every regime (points a frame, depth noise, occlusion, frame rate) and
        write OUT/study.md: orderings, equal-compute winners, the paper's claims, and when the spatial
        priors help. Rerun the same command to resume."""
        from ..experiments import study as st
        from ..experiments import sweep as sw
        from ..viz.study import write_study_figure
        from .sweep import _figures

        with user_errors():
            if scheduler and workers is not None:
                raise ArgumentError("--workers sizes the embedded LocalCluster; it cannot be used with --scheduler")
            names = st.parse_regimes(regimes)
            base = sw.SweepSpec(clips=_clips(bvh), priors=tuple(p for p in priors.replace(" ", "").split(",") if p),
                                particles=_int_list(particles, "particles"), trials=trials, frames=frames,
                                seed=seed, sensor_seed=sensor_seed, ground_truth=ground_truth,
                                gt_particles=gt_particles, protocol="fair", train=tuple(train or ()),
                                std_factors=_float_list(std_factors, "std-factors"))
            reporter = _Reporter(quiet)
            try:
                outcomes = st.run_study(base, names, out, scheduler=scheduler, n_workers=workers,
                                        progress=reporter, on_status=reporter.status)
            finally:
                reporter.close()
            specs = st.regime_specs(base, names)
            for r, spec in specs.items():
                _figures(spec, out / r)
            write_study_figure(specs, out)
        failures = sum(len(o.failures) for o in outcomes.values())
        if not quiet:
            done = sum(o.done for o in outcomes.values())
            total = sum(o.total for o in outcomes.values())
            typer.echo(f"study: {done} of {total} runs in {len(names)} regimes; wrote {out / 'study.md'}", err=True)
        if failures:
            typer.secho(f"{failures} runs failed; rerun the command to retry them", fg=typer.colors.RED, err=True)
            raise typer.Exit(1)
