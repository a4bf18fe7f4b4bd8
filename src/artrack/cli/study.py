"""``artrack study``: the fair comparison of the priors across regimes (a set of resumable sweeps)."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import user_errors
from ._config import config_option, write_resolved_config
from ._text import PATH_LIMIT, safe
from ._options import (FILTER, PARTICLE_ITEMS, SENSOR, GroundTruth, Items, argument, frames_option,
                       ground_truth_option,
                       gt_particles_option, list_option, out_option, particle_list_option, prior_list_option,
                       quiet_option, scheduler_option, seed_option, sensor_seed_option, std_factors_option,
                       train_option, trials_option, workers_option)
from .sweep import _clips, _particles, _priors, _Reporter, _std_factors
from ..errors import ArgumentError
from ..experiments.study import REGIMES
from ..experiments.sweep.spec import ABLATIONS, PIPELINES
from ..tracking.config import PAPER_PRIORS

#: ``--conditions``: the study's regimes (:data:`artrack.experiments.study.REGIMES`)
CONDITION_ITEMS = Items(str, choices=tuple(REGIMES))
#: ``--pipeline``: the trackers compared (the paper's filter, ``artrack track``'s default pipeline)
PIPELINE_ITEMS = Items(str, choices=PIPELINES)
#: ``--ablate``: the parts of the default pipeline switched off one at a time (or all of them)
ABLATE_ITEMS = Items(str, choices=ABLATIONS, extra=("all",))


def register(app: typer.Typer) -> None:
    @app.command("study")
    def study(
        bvh: list[str] = argument(..., metavar="BVH...", help="Clips (at least two, or give --train)."),
        frames: int | None = frames_option(60),
        ground_truth: GroundTruth = ground_truth_option(),
        gt_particles: int = gt_particles_option(),
        conditions: str | None = list_option(None, "--conditions", items=CONDITION_ITEMS, panel=SENSOR,
                                             metavar="NAME,...", show_default="all of them",
                                             help="The study's conditions (regimes), comma-separated: "
                                                  f"{', '.join(REGIMES)}."),
        prior: str = prior_list_option(",".join(PAPER_PRIORS), "Priors to compare, comma-separated."),
        train: list[str] | None = train_option("A clip to train on (repeatable).",
                                               show_default="each clip is trained on the others"),
        std_factors: str | None = std_factors_option(),
        particles: str = particle_list_option("100,250"),
        pipeline: str = list_option(",".join(PIPELINES), "--pipeline", items=PIPELINE_ITEMS, panel=FILTER,
                                    metavar="NAME,...",
                                    help="Trackers to compare the priors in, comma-separated: paper (the paper's "
                                         "filter) and default (artrack track's pipeline, with a regime library "
                                         "trained without the scored clip)."),
        ablate: str | None = list_option(None, "--ablate", items=ABLATE_ITEMS, panel=FILTER, metavar="PART,...",
                                         show_default="none",
                                         help="Parts of the default pipeline to switch off, one at a time, at the "
                                              f"baseline condition with every prior: {', '.join(ABLATIONS)}, "
                                              "or all."),
        ablate_particles: str | None = list_option(None, "--ablate-particles", items=PARTICLE_ITEMS, panel=FILTER,
                                                   metavar="N,...", show_default="the --particles counts",
                                                   help="Particle counts of the ablation runs, comma-separated."),
        trials: int = trials_option(3),
        out: Path = out_option(..., "Output folder: one sweep a condition, study.md and config.toml."),
        quiet: bool = quiet_option(),
        seed: int = seed_option("Root seed of the runs (each run's seed is drawn from it)."),
        sensor_seed: int = sensor_seed_option(),
        scheduler: str | None = scheduler_option(),
        workers: int | None = workers_option(),
        config: Path | None = config_option(),
    ):
        """Run the fair comparison in every condition (points a frame, depth noise, occlusion, frame rate), in the
        paper's filter and the default pipeline (and its ablations), and write OUT/verdicts.json (each spatial
        prior's paired gain over the angular prior with a clustered-bootstrap 95 % interval) and OUT/study.md.
        Rerun the same command (or --config OUT/config.toml) to resume."""
        from ..experiments import study as st
        from ..experiments import sweep as sw
        from ..viz.study import write_study_figure
        from .sweep import _figures

        with user_errors():
            if scheduler and workers is not None:
                raise ArgumentError("--workers sizes the embedded LocalCluster; it cannot be used with --scheduler")
            names = st.parse_regimes(conditions)
            pipelines = st.parse_pipelines(pipeline)
            ablations = st.parse_ablations(ablate)
            ablate_n = _particles(ablate_particles) if ablate_particles else None
            base = sw.SweepSpec(clips=_clips(bvh), priors=_priors(prior), particles=_particles(particles),
                                trials=trials, frames=frames, seed=seed, sensor_seed=sensor_seed,
                                ground_truth=ground_truth, gt_particles=gt_particles, protocol="fair",
                                train=tuple(train or ()), std_factors=_std_factors(std_factors))
            from ..experiments.sweep.folder import check_study_folder, claim_study_folder
            from ._checks import sweep_inputs

            specs = st.study_specs(base, names, pipelines, ablations, ablate_n)
            check_study_folder(out, list(specs), base.clip_names, sweep_inputs(base))  # before the cluster starts
            claim_study_folder(out, list(specs))  # the manifest before the files it lists (config.toml, study.md)
            reporter = _Reporter(quiet)
            try:
                outcomes = st.run_study(base, names, out, pipelines=pipelines, ablations=ablations,
                                        ablate_particles=ablate_n, scheduler=scheduler, n_workers=workers,
                                        progress=reporter, on_status=reporter.status)
            finally:
                reporter.close()
            for r, spec in specs.items():
                _figures(spec, out / r)
            write_study_figure(specs, out)
            write_resolved_config(out)  # --config OUT/config.toml repeats (resumes) the study
        failures = sum(len(o.failures) for o in outcomes.values())
        if not quiet:
            done = sum(o.done for o in outcomes.values())
            total = sum(o.total for o in outcomes.values())
            typer.echo(f"study: {done} of {total} runs in {len(outcomes)} sweeps; wrote "
                       f"{safe(out / 'study.md', PATH_LIMIT)}", err=True)
        if failures:
            typer.secho(f"{failures} runs failed; rerun the command to retry them", fg=typer.colors.RED, err=True)
            raise typer.Exit(1)
