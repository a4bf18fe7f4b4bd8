"""``artrack sweep``: the paper's comparison of the priors (Figs. 4 and 6), resumable, on Dask."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import typer

from . import _checks
from ._common import user_errors
from ._config import config_option, write_resolved_config
from ..errors import ArgumentError

BUILTIN = "default"


def _int_list(text: str, what: str) -> tuple:
    try:
        vals = tuple(int(v) for v in text.replace(" ", "").split(",") if v)
    except ValueError:
        raise ArgumentError(f"--{what} takes comma-separated integers, got {text!r}") from None
    if not vals:
        raise ArgumentError(f"--{what} is empty")
    return vals


def _float_list(text: str | None, what: str) -> tuple:
    if not text:
        return ()
    try:
        return tuple(float(v) for v in text.replace(" ", "").split(",") if v)
    except ValueError:
        raise ArgumentError(f"--{what} takes comma-separated numbers, got {text!r}") from None


def _clips(bvh: list[str]) -> tuple:
    out = []
    for b in bvh:
        if b == BUILTIN and not os.path.exists(b):
            out.append(None)
        elif not os.path.isfile(b):
            raise ArgumentError(f"BVH file not found: {b}")
        else:
            out.append(b)
    return tuple(out)


class _Reporter:
    """Progress over tasks: a rich bar on a terminal, a line every ~10% otherwise, nothing when quiet."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.bar = None
        self.task = None
        self.last = -1

    def status(self, msg: str) -> None:
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.console.print(msg, style="dim")
        else:
            typer.echo(msg, err=True)

    def __call__(self, done: int, total: int, row) -> None:
        if self.quiet or total == 0:
            return
        if sys.stderr.isatty():
            if self.bar is None:
                from rich.console import Console
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
                    TimeRemainingColumn

                self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                    TimeRemainingColumn(), TextColumn("{task.description}"),
                                    console=Console(stderr=True))
                self.bar.start()
                self.task = self.bar.add_task("", total=total)
            desc = "" if row is None else f"{row['clip']} {row['prior']} N={row['particles']} #{row['trial']}"
            self.bar.update(self.task, completed=done, description=desc)
        else:
            step = max(1, total // 10)
            if done == total or (done // step) != (self.last // step):
                typer.echo(f"sweep: {done}/{total} runs", err=True)
            self.last = done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def register(app: typer.Typer) -> None:
    @app.command("sweep")
    def sweep(
        bvh: list[str] = typer.Argument(..., metavar="BVH...",
                                        help="Clips to track (BVH files; 'default' is the built-in motion)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (results, figures, report, run files)."),
        priors: str = typer.Option("angular,projected,tangent", "--priors", help="Comma-separated priors."),
        particles: str = typer.Option("25,50,100,250,500,1000,1500", "--particles",
                                      help="Comma-separated particle counts."),
        trials: int = typer.Option(5, "--trials", help="Trials per clip, prior and particle count."),
        frames: int | None = typer.Option(None, "--frames", help="Frames from the start of each clip "
                                             "(default: whole clips)."),
        points: int = typer.Option(1000, "--points", help="Points a frame of the simulated camera."),
        seed: int = typer.Option(0, "--seed", help="Root seed of the runs (SeedSequence)."),
        sensor_seed: int = typer.Option(0, "--sensor-seed", help="Seed of the simulated camera."),
        ground_truth: str = typer.Option("recorded", "--ground-truth",
                                         help="'recorded' (the motion capture) or 'pf' (the paper's "
                                              "pseudo-ground-truth: a projected-prior filter)."),
        gt_particles: int = typer.Option(10000, "--gt-particles", help="Particles of the pseudo-ground-truth."),
        solver: str | None = typer.Option(None, "--solver", help="Projection solver of the projected "
                                                 "prior: lm-fast, lm or steepest (default: lm under the paper "
                                                 "protocol, whose rows it reproduces; lm-fast under fair)."),
        resampling: str = typer.Option("systematic", "--resampling", help="Resampling scheme."),
        protocol: str = typer.Option("paper", "--protocol",
                                     help="'paper' (each prior learned on the clip it is scored on, as in the "
                                          "paper) or 'fair' (a prior library learned and calibrated on the other "
                                          "clips, on --train clips, or the bundled one for a single clip)."),
        train: list[str] | None = typer.Option(None, "--train", help="Fair protocol: BVH clips to train on "
                                                  "(repeatable; default: the sweep's other clips)."),
        std_factors: str | None = typer.Option(None, "--std-factors",
                                               help="Sensitivity: also run every prior with every std × "
                                                    "each factor, e.g. 0.5,1,1.5,2,3."),
        sensitivity_particles: str | None = typer.Option(None, "--sensitivity-particles",
                                                         help="Particle counts of the sensitivity runs "
                                                              "(default: the smallest and largest)."),
        frame_step: int = typer.Option(1, "--frame-step", help="Keep every k-th frame (2: 30 Hz clips at 15 Hz)."),
        depth_noise: float = typer.Option(1.0, "--depth-noise", help="Factor on the camera's depth noise."),
        occlusion: str | None = typer.Option(None, "--occlusion",
                                             help="START:STOP fractions of each clip during which an occluder "
                                                  "hides the image-right half of the body, e.g. 0.3:0.7."),
        scheduler: str | None = typer.Option(None, "--scheduler",
                                                help="Address of a running Dask scheduler (tcp://HOST:PORT); "
                                                     "default: an embedded LocalCluster."),
        workers: int | None = typer.Option(None, "--workers", help="LocalCluster workers (default: one a "
                                              "core)."),
        limit: int | None = typer.Option(None, "--limit", help="Run at most this many pending runs, then "
                                            "stop (rerun to go on)."),
        dry_run: bool = typer.Option(False, "--dry-run", help="List the runs (done or pending) and exit."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress output."),
        adopt: bool = typer.Option(False, "--adopt", help="Accept a folder with run files but no sweep.json "
                                                          "(runs sealed with other settings are run again)."),
        force: bool = typer.Option(False, "--force", help="Run even when the memory estimate exceeds what the "
                                                          "machine has."),
        scheduler_timeout: float = typer.Option(30.0, "--scheduler-timeout", min=0.1,
                                                help="Seconds to connect to --scheduler and get its handshake."),
        config: Path | None = config_option(),
    ):
        """Compare the priors: error, smoothness and running time against particles (paper Figs. 4, 6).

        Every finished run is saved at once under OUT/runs/, so rerunning the
        same command resumes; results.csv, report.md and OUT/<clip>/fig4.png
        are rebuilt from the run files at the end.
        """
        from ..experiments import sweep as sw

        with user_errors():
            spec = sw.SweepSpec(clips=_clips(bvh), priors=tuple(p for p in priors.replace(" ", "").split(",") if p),
                                particles=_int_list(particles, "particles"), trials=trials, frames=frames,
                                points=points, seed=seed, sensor_seed=sensor_seed, ground_truth=ground_truth,
                                gt_particles=gt_particles, solver=solver, resampling=resampling,
                                protocol=protocol, train=tuple(train or ()),
                                std_factors=_float_list(std_factors, "std-factors"),
                                sensitivity_particles=(_int_list(sensitivity_particles, "sensitivity-particles")
                                                       if sensitivity_particles else ()),
                                frame_step=frame_step, depth_noise=depth_noise, occlusion=occlusion)
            if scheduler and workers is not None:
                raise ArgumentError("--workers sizes the embedded LocalCluster; it cannot be used with --scheduler")
            if dry_run:
                rows = sw.plan(spec, out, adopt=adopt)
                n_done = sum(d for _, _, d in rows)
                for key, s, done in rows:
                    typer.echo(f"{key.clip}\t{key.prior}\t{key.particles}\t{key.trial}\t{s}\t"
                               f"{'done' if done else 'pending'}" + (f"\tstd×{key.factor:g}" if key.factor else ""))
                extra = (f"; plus the pseudo-ground-truth filter ({spec.gt_particles} particles) per clip"
                         if spec.ground_truth == "pf" else "")
                typer.echo(f"{len(rows)} runs: {n_done} done, {len(rows) - n_done} pending{extra}", err=True)
                return
            _checks.before_sweep(spec, out, scheduler, workers, force)
            reporter = _Reporter(quiet)
            try:
                outcome = sw.run_sweep(spec, out, scheduler=scheduler, n_workers=workers, limit=limit,
                                       progress=reporter, on_status=reporter.status, adopt=adopt,
                                       timeout=scheduler_timeout)
            except KeyboardInterrupt:
                reporter.close()
                write_resolved_config(out)
                _figures(spec, out)
                done = sum(sw.RunStore(out).done(k) for k in sw.tasks(spec))  # no re-hashing of the clips
                typer.secho(f"interrupted: {done} of {len(sw.tasks(spec))} runs are saved in {out}; rerun the "
                            f"same command to resume", fg=typer.colors.YELLOW, err=True)
                raise typer.Exit(130) from None
            finally:
                reporter.close()
            write_resolved_config(out)  # beside sweep.json: --config OUT/config.toml repeats the sweep
            _figures(spec, out)
        if outcome.rejected:
            typer.secho(f"{len(outcome.rejected)} run files failed their check (edited, damaged or made with other "
                        f"settings) and were run again", fg=typer.colors.YELLOW, err=True)
        if not quiet:
            typer.echo(f"{outcome.ran} runs done now, {outcome.skipped} already done, {outcome.done} of "
                       f"{outcome.total} in all ({outcome.seconds:.1f} s)", err=True)
            typer.echo(f"wrote {out / 'results.csv'}, {out / 'report.md'} and "
                       f"{', '.join(str(out / c / 'fig4.png') for c in spec.clip_names)}", err=True)
        if outcome.failures:
            for what, msg in outcome.failures:
                label = what.label if hasattr(what, "label") else what
                if "KilledWorker" in msg or msg.endswith("cancelled") or msg.endswith("lost"):
                    msg += " (its worker died: out of memory? fewer particles or --workers may help)"
                typer.secho(f"failed: {label}: {msg}", fg=typer.colors.RED, err=True)
            typer.secho(f"{len(outcome.failures)} runs failed; rerun the command to retry them",
                        fg=typer.colors.RED, err=True)
            raise typer.Exit(1)
        if not outcome.complete and not quiet:
            typer.echo(f"{outcome.total - outcome.done} runs still pending; rerun the same command to go on",
                       err=True)


def _figures(spec, out) -> None:
    from ..viz.sweep import write_sweep_figures

    write_sweep_figures(spec, out)
