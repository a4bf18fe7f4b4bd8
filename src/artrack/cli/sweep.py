"""``artrack sweep``: the paper's comparison of the priors (Figs. 4 and 6), resumable, on Dask."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import typer

from . import _checks
from ._common import user_errors
from ._config import config_option, write_resolved_config
from ._text import MESSAGE_LIMIT, PATH_LIMIT, console, markup_safe, safe
from ._options import (INPUT, PARTICLE_ITEMS, PRIOR, PRIOR_ITEMS, RUN, SENSOR, STD_FACTOR_ITEMS, GroundTruth, Protocol,
                       Solver, argument, force_option, list_option, frames_option, ground_truth_option, gt_particles_option,
                       option, out_option, parsed_by, particle_list_option, prior_list_option, quiet_option, scheduler_option,
                       seed_option, sensor_seed_option, sim_points_option, std_factors_option, train_option,
                       trials_option, workers_option)
from ..errors import ArgumentError
from ..experiments.sweep.spec import PAPER_PARTICLES
from ..tracking.config import PAPER_PRIORS

BUILTIN = "default"


def _priors(text: str) -> tuple:
    """``--prior``'s names (the sweep puts them in its canonical order)."""
    return PRIOR_ITEMS.parse(text, "--prior")


def _particles(text: str | None, option: str = "--particles") -> tuple:
    return () if text is None else PARTICLE_ITEMS.parse(text, option)


def _std_factors(text: str | None) -> tuple:
    return () if text is None else STD_FACTOR_ITEMS.parse(text, "--std-factors")


def _parse_occlusion(text: str):
    """``--occlusion START:STOP`` (imported when used: ``artrack --help`` stays fast)."""
    from ..simulation.perturbations import parse_occlusion

    return parse_occlusion(text)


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
        if self.bar is not None:  # a status may name a clip or a file: text, never markup
            self.bar.console.print(markup_safe(msg, MESSAGE_LIMIT), style="dim")
        else:
            typer.echo(safe(msg, MESSAGE_LIMIT), err=True)

    def __call__(self, done: int, total: int, row) -> None:
        if self.quiet or total == 0:
            return
        if sys.stderr.isatty():
            if self.bar is None:
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
                    TimeRemainingColumn

                self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                    TimeRemainingColumn(), TextColumn("{task.description}", markup=False),
                                    console=console(stderr=True))
                self.bar.start()
                self.task = self.bar.add_task("", total=total)
            desc = "" if row is None else safe(f"{row['clip']} {row['prior']} N={row['particles']} #{row['trial']}",
                                               PATH_LIMIT)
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
        bvh: list[str] = argument(..., metavar="BVH...",
                                  help="Clips to track (BVH files; 'default' is the built-in motion)."),
        frames: int | None = frames_option(),
        frame_step: int = option(1, "--frame-step", min=1, max=100, panel=INPUT,
                                 help="Keep every k-th frame (2: 30 Hz clips tracked at 15 Hz)."),
        ground_truth: GroundTruth = ground_truth_option(),
        gt_particles: int = gt_particles_option(),
        sim_points: int = sim_points_option(),
        depth_noise_factor: float = option(1.0, "--depth-noise-factor", min=0.0, max=100.0, panel=SENSOR,
                                           help="Factor on the simulated camera's depth noise (0: none)."),
        occlusion: str | None = option(None, "--occlusion", panel=SENSOR, metavar="START:STOP",
                                       callback=parsed_by(_parse_occlusion, ArgumentError),
                                       help="Fractions of each clip during which an occluder hides the "
                                            "image-right half of the body, e.g. 0.3:0.7."),
        prior: str = prior_list_option(",".join(PAPER_PRIORS), "Priors to compare, comma-separated."),
        protocol: Protocol = option("paper", "--protocol", panel=PRIOR,
                                    help="paper (each prior learned on the clip it is scored on, as in the "
                                         "paper) or fair (a prior library learned and calibrated on the other "
                                         "clips, on --train clips, or the bundled one for a single clip)."),
        train: list[str] | None = train_option("Fair protocol: a clip to train on (repeatable).",
                                               show_default="the sweep's other clips"),
        std_factors: str | None = std_factors_option(),
        sensitivity_particles: str | None = list_option(None, "--sensitivity-particles", items=PARTICLE_ITEMS,
                                                        panel=PRIOR, metavar="N,...",
                                                        show_default="the smallest and largest of --particles",
                                                        help="With --std-factors: the particle counts of the "
                                                             "sensitivity runs, comma-separated."),
        solver: Solver | None = option(None, "--solver", panel=PRIOR,
                                       show_default="lm under the paper protocol, lm-fast under fair",
                                       help="Projection solver of the projected prior (lm reproduces the "
                                            "paper protocol's recorded rows; steepest is the paper's own)."),
        particles: str = particle_list_option(",".join(map(str, PAPER_PARTICLES))),
        trials: int = trials_option(5),
        out: Path = out_option(..., "Output folder (results, figures, report, run files)."),
        quiet: bool = quiet_option(),
        seed: int = seed_option("Root seed of the runs (each run's seed is drawn from it)."),
        sensor_seed: int = sensor_seed_option(),
        scheduler: str | None = scheduler_option(),
        scheduler_timeout: float = option(30.0, "--scheduler-timeout", min=0.1, max=3600.0, panel=RUN,
                                          help="Seconds to connect to --scheduler and get its handshake."),
        workers: int | None = workers_option(),
        limit: int | None = option(None, "--limit", min=0, max=10 ** 9, panel=RUN, show_default="all",
                                   help="Run at most this many pending runs, then stop (rerun to go on; 0 "
                                        "rebuilds the results and figures only)."),
        dry_run: bool = option(False, "--dry-run", panel=RUN, help="List the runs (done or pending) and exit."),
        adopt: bool = option(False, "--adopt", panel=RUN,
                             help="Accept a folder with run files but no sweep.json (runs sealed with other "
                                  "settings are run again)."),
        force: bool = force_option(),
        config: Path | None = config_option(),
    ):
        """Compare the priors: error, smoothness and running time against particles (paper Figs. 4, 6).

        Every finished run is saved at once under OUT/runs/, so rerunning the
        same command resumes; results.csv, report.md and OUT/<clip>/fig4.png
        are rebuilt from the run files at the end.
        """
        from ..experiments import sweep as sw

        with user_errors():
            if sensitivity_particles is not None and std_factors is None:
                raise ArgumentError("--sensitivity-particles is for the sensitivity runs of --std-factors")
            spec = sw.SweepSpec(clips=_clips(bvh), priors=_priors(prior), particles=_particles(particles),
                                trials=trials, frames=frames, points=sim_points, seed=seed, sensor_seed=sensor_seed,
                                ground_truth=ground_truth, gt_particles=gt_particles, solver=solver,
                                protocol=protocol, train=tuple(train or ()), std_factors=_std_factors(std_factors),
                                sensitivity_particles=_particles(sensitivity_particles, "--sensitivity-particles"),
                                frame_step=frame_step, depth_noise=depth_noise_factor, occlusion=occlusion)
            if scheduler and workers is not None:
                raise ArgumentError("--workers sizes the embedded LocalCluster; it cannot be used with --scheduler")
            _checks.check_sweep_out(spec, out, adopt)  # a user's folder or a track run folder: refused, dry run too
            if dry_run:
                rows = sw.plan(spec, out, adopt=adopt)
                n_done = sum(d for _, _, d in rows)
                for key, s, done in rows:
                    typer.echo(f"{safe(key.clip)}\t{key.prior}\t{key.particles}\t{key.trial}\t{safe(s)}\t"
                               f"{'done' if done else 'pending'}" + (f"\tstd×{key.factor:g}" if key.factor else ""))
                extra = (f"; plus the pseudo-ground-truth filter ({spec.gt_particles} particles) per clip"
                         if spec.ground_truth == "pf" else "")
                typer.echo(f"{len(rows)} runs: {n_done} done, {len(rows) - n_done} pending{extra}", err=True)
                return
            _checks.before_sweep(spec, out, scheduler, workers, force, adopt)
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
                typer.secho(f"interrupted: {done} of {len(sw.tasks(spec))} runs are saved in {safe(out, PATH_LIMIT)}; "
                            f"rerun the same command to resume", fg=typer.colors.YELLOW, err=True)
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
            wrote = ", ".join(str(out / c / "fig4.png") for c in spec.clip_names)
            typer.echo(safe(f"wrote {out / 'results.csv'}, {out / 'report.md'} and {wrote}", MESSAGE_LIMIT), err=True)
        if outcome.failures:
            for what, msg in outcome.failures:
                label = what.label if hasattr(what, "label") else what
                if "KilledWorker" in msg or msg.endswith("cancelled") or msg.endswith("lost"):
                    msg += " (its worker died: out of memory? fewer particles or --workers may help)"
                typer.secho(f"failed: {safe(label, PATH_LIMIT)}: {safe(msg, MESSAGE_LIMIT)}", fg=typer.colors.RED,
                            err=True)
            typer.secho(f"{len(outcome.failures)} runs failed; rerun the command to retry them",
                        fg=typer.colors.RED, err=True)
            raise typer.Exit(1)
        if not outcome.complete and not quiet:
            typer.echo(f"{outcome.total - outcome.done} runs still pending; rerun the same command to go on",
                       err=True)


def _figures(spec, out) -> None:
    from ..viz.sweep import write_sweep_figures

    write_sweep_figures(spec, out)
