"""``artrack learn``: build a prior library (priors.json) from the user's own recordings."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import user_errors
from ._text import MESSAGE_LIMIT, PATH_LIMIT, console, markup_safe, safe
from ._options import (FILTER, INPUT, LIBRARY_PRIOR_ITEMS, OUTPUT, PARTICLE_ITEMS, PRIOR, RUN, SEED_ITEMS, Dynamics,
                       FactorCriterion, Settings, Study, VelocityScope, argument, frames_option, given, list_option,
                       option, out_option, particle_list_option, prior_list_option, quiet_option, seed_option)


def _say(msg) -> None:
    """A progress line of the fitting (it may name a clip): as text, on stderr."""
    typer.echo(safe(msg, MESSAGE_LIMIT), err=True)


def _print_summary(lib, out: Path) -> None:
    """The library's calibration as a table; the output path prints as text, never as markup."""
    from rich.table import Table

    t = Table(title=f"artrack learn: {lib.n_clips} clips, {lib.provenance['frames']} frames -> "
                    f"{markup_safe(out, PATH_LIMIT)}")
    for col in ("prior", "dynamics", "global factor", "largest point corrections"):
        t.add_column(col)
    for prior, per in lib.calibration.items():
        for dyn, cal in per.items():
            pts = sorted(cal["points"].items(), key=lambda kv: -abs(__import__("math").log(kv[1])))[:4]
            t.add_row(markup_safe(prior), markup_safe(dyn), f"{cal['factor']:g}",
                      ", ".join(f"{markup_safe(k)} ×{v:.2f}" for k, v in pts))
    console().print(t)
    trunk = lib.trunk_prior
    if trunk is not None:  # the static prior on the torso against the pelvis and the hips' abduction and twist
        console().print("trunk prior (rad): " + ", ".join(f"{markup_safe(n)} {m:+.3f} ± {s:.3f}" for n, m, s in
                                                          zip(trunk.dof_names, trunk.mean, trunk.std)))


def _evaluate(study, clips, out, rows_file, quiet, **kw) -> None:
    """``artrack learn --evaluate STUDY``: run the study (or read ``rows_file``), print each cell's mean E and
    the paired verdicts of its kinds of run (:func:`artrack.experiments.generalise.paired_verdicts`)."""
    from ..errors import ArgumentError, ArtrackError
    from ..experiments.generalise import check_rows, paired_verdicts, run_study, summary
    from ._common import write_json

    with user_errors():
        if rows_file is not None:
            if clips:
                raise ArgumentError("--rows summarises an earlier study: give no CLIPS with it")
            from ..io._reading import parse_json, read_input_text

            try:  # a regular file only, never blocking, at most ROWS_MAX_BYTES, nested at most MAX_NESTING deep
                saved = parse_json(read_input_text(rows_file, "rows", error=ArgumentError), rows_file, ArgumentError)
                rows = saved["rows"]
                study = study or saved["study"]
            except ArtrackError:  # already names the file: not a regular file, too large, too deep, not JSON
                raise
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise ArgumentError(f"{rows_file}: not the rows of an artrack learn --evaluate study ({exc})") \
                    from None
            if saved.get("study") not in (None, study):
                raise ArgumentError(f"{rows_file} holds a {saved['study']!r} study, not {study!r}")
            check_rows(rows, rows_file)
        else:
            if not clips or out is None:
                raise ArgumentError("--evaluate needs the CLIPS and --out FILE for the rows (or --rows FILE)")
            _check_out(out, clips)  # before any clip is read or any library fitted
            cache = kw["cache"]
            if cache is not None and (cache.is_symlink() and not cache.exists() or cache.exists()
                                      and not cache.is_dir()):
                raise ArgumentError(f"--cache {cache} exists and is not a folder; give a folder for the held-out "
                                    "libraries")
            if kw["frames"] == 1:
                raise ArgumentError("--frames must be 0 (the whole clips) or at least 2 (one given, one tracked), "
                                    "got 1")
            rows = run_study(study, [str(c) for c in clips], priors=LIBRARY_PRIOR_ITEMS.parse(kw["priors"], "--prior"),
                             particles=list(PARTICLE_ITEMS.parse(kw["particles"], "--particles")),
                             seeds=list(SEED_ITEMS.parse(kw["seeds"], "--seeds")), frames=kw["frames"] or None,
                             dynamics=kw["dynamics"],
                             clips=kw["only"], factor=kw["factor"], velocity=kw["velocity"], cache=kw["cache"],
                             settings=kw["settings"], progress=None if quiet else _say)
        verdicts = paired_verdicts(study, rows)
        if rows_file is None:
            from ..io.outputs import FORMATS

            write_json(out, {"format": FORMATS["study_rows"], "study": study, "frames": kw["frames"] or None,
                             "settings": kw["settings"], "rows": rows, "paired": verdicts})
    for key in summary(rows):
        typer.echo(" ".join(safe(k) for k in key[:5]) + f" E={100 * key[5]:.2f}cm max={100 * key[6]:.1f}cm")
    for v in verdicts:
        p = v["p_worse"] if v["difference"] > 0 else v["p_better"]
        spread = "" if v["seeds"] < 2 else f" ± {100 * v['se']:.2f}"
        typer.echo(f"{safe(v['clip'])} {safe(v['prior'])} N={v['particles']}: {safe(v['a'])} - {safe(v['b'])} = "
                   f"{100 * v['difference']:+.2f}{spread} cm over {v['seeds']} seed{'s' if v['seeds'] != 1 else ''} "
                   f"({safe(v['a'])} better in {v['a_better']}): {v['verdict']}"
                   + ("" if v["seeds"] < 2 else f" (p = {p:.3f})"))
    if verdicts:
        worse = sum(v["verdict"] == "worse" for v in verdicts)
        typer.echo(f"{worse} of {len(verdicts)} cells worse at the one-sided 5 % level "
                   f"(about {0.05 * len(verdicts):.1f} expected by chance alone if nothing differed)")


#: the options each way of running ``artrack learn`` uses (Python names); any other option given is an error
MODES = {
    "library": {"clips", "out", "calibrate", "attribution", "rate", "seed", "mixture", "regimes", "factor",
                "velocity", "quiet"},
    "evaluate": {"clips", "out", "evaluate", "prior", "particles", "seeds", "frames", "only", "dynamics", "factor",
                 "velocity", "cache", "settings", "quiet"},
    "rows": {"rows_file", "evaluate", "quiet", "clips"},  # CLIPS: refused by _evaluate, with the reason
}
_NOT_HERE = {"library": "is for --evaluate STUDY (without it, learn writes a library)",
             "evaluate": "is for writing a library (learn without --evaluate)",
             "rows": "has no effect with --rows, which summarises an earlier study's rows"}


def _check_mode(ctx: typer.Context, mode: str) -> None:
    """Refuse an option the chosen way of running learn would ignore (it was given for a reason)."""
    from ..errors import ArgumentError

    for p in ctx.command.params:
        if p.name in ctx.params and p.name not in MODES[mode] and given(ctx, p.name):
            name = "/".join(o for o in (*p.opts, *p.secondary_opts) if o.startswith("--")) or p.name
            raise ArgumentError(f"{name} {_NOT_HERE[mode]}")


def _check_kind(ctx: typer.Context, mixture: bool, regimes: bool, factor: str) -> None:
    """The options a mixture or a regime library cannot take."""
    from ..errors import ArgumentError

    if mixture and regimes:
        raise ArgumentError("--mixture and --regimes are two kinds of library: give at most one")
    if (mixture or regimes) and factor != "energy":
        raise ArgumentError(f"--factor tracking is for a pooled library; {'--mixture' if mixture else '--regimes'} "
                            f"calibrates by the energy score")
    if regimes and given(ctx, "velocity"):
        raise ArgumentError("--velocity is for a pooled library or a mixture; --regimes sets its own (the root "
                            "and the legs moving, the root standing)")


def _fit_regimes(training, out, quiet, **kw) -> None:
    from ..priors.library.regimes import fit_regimes, save_regimes

    reg = fit_regimes(training, progress=None if quiet else _say, **kw)
    save_regimes(reg, out)
    if not quiet:
        typer.echo(f"{safe(out, PATH_LIMIT)}: two regimes of {reg.n_clips} clips; moving: velocity on the root "
                   f"and the legs; standing: {len(reg.standing.provenance['stretches'])} stretches, "
                   f"{reg.standing.provenance['frames']} frames; the standing regime's calibration:")
        _print_summary(reg.standing, out)


def _fit_mixture(training, out, quiet, **kw) -> None:
    from ..priors.library.mixture import fit_mixture, save_mixture

    mix = fit_mixture(training, progress=None if quiet else (lambda i, n: typer.echo(f"component {i} of {n}",
                                                                                    err=True)), **kw)
    save_mixture(mix, out)
    if not quiet:
        typer.echo(f"{safe(out, PATH_LIMIT)}: a mixture of {len(mix.components)} components ({mix.n_clips} clips), "
                   f"switching {mix.switching:g} a frame")


def _fit_pooled(training, motions, out, quiet, factor, **kw) -> None:
    from ..priors.library.pooled import fit_library, save_library

    say = None if quiet else _say
    lib = fit_library(training, progress=say, **kw)
    if kw["calibrate"] and factor == "tracking":
        from ..experiments.factor import choose_factor_by_tracking

        names = [f"{i}:{c.name}" for i, c in enumerate(training)]  # unique even for equal stems
        lib = choose_factor_by_tracking(lib, dict(zip(names, training)), dict(zip(names, motions)),
                                        dynamics=("random-walk", "constant-velocity"), progress=say)
    save_library(lib, out)
    if not quiet:
        _print_summary(lib, out)


def _check_out(out: Path, clips) -> None:
    """--out: never one of the CLIPS ("PATH@N" names PATH), a special file or a file artrack did not write."""
    from ..errors import ArgumentError
    from ..experiments.generalise import split_start
    from ._checks import check_writable_file

    def path_of(spec):
        try:
            return Path(split_start(spec)[0])
        except ArgumentError:  # a bad "@N": said when the clip is read
            return Path(spec)

    check_writable_file(out, [("the clip", path_of(c)) for c in clips])


def _learn(ctx, clips, out, calibrate, attribution, rate, seed, mixture, regimes, factor, velocity, quiet) -> None:
    """``artrack learn CLIPS --out FILE``: a pooled library, a mixture or two regimes."""
    from ..errors import ArgumentError
    from ..experiments.generalise import read_from_start
    from ..priors.library.pooled import prepare_training

    if not clips or out is None:
        raise ArgumentError("give the CLIPS to learn from and --out FILE (or --evaluate STUDY, or "
                            "--rows FILE to summarise an earlier study)")
    _check_kind(ctx, mixture, regimes, factor)
    _check_out(out, clips)  # before any clip is read or fitted
    training, motions = [], []
    for spec in clips:
        path, motion = read_from_start(spec)
        if not quiet:
            typer.echo(f"fitting {safe(path, PATH_LIMIT)} ({motion.n_frames} frames, {motion.frame_rate:g} Hz)",
                       err=True)
        training.append(prepare_training(motion, rate=rate))
        motions.append(motion)
    kw = {"calibrate": calibrate, "attribution": attribution or (), "rate": rate, "seed": seed}
    if regimes:
        _fit_regimes(training, out, quiet, **kw)
    elif mixture:
        _fit_mixture(training, out, quiet, velocity=velocity, **kw)
    else:
        _fit_pooled(training, motions, out, quiet, factor, velocity=velocity, **kw)


def register(app: typer.Typer) -> None:
    @app.command("learn")
    def learn(
        ctx: typer.Context,
        clips: list[str] | None = argument(None, help="BVH recordings to learn from (any rate; decimated to "
                                                      "--rate). PATH@N starts that clip at frame N (e.g. @1 to "
                                                      "skip a reference pose)."),
        rate: float = option(30.0, "--rate", min=1.0, max=1000.0, panel=INPUT,
                             help="Frames per second of the library (the clips are decimated to it)."),
        rows_file: Path | None = option(None, "--rows", panel=INPUT, metavar="FILE",
                                        help="Summarise the rows of an earlier study's --out instead of "
                                             "tracking (no CLIPS)."),
        frames: int = frames_option(60, "With --evaluate: frames a run (0: the whole clips).", min=0),
        only: list[str] | None = option(None, "--only", panel=INPUT, metavar="CLIP",
                                        help="With --evaluate: track only this clip (repeatable; the libraries "
                                             "still learn from every other clip).", show_default="every clip"),
        calibrate: bool = option(True, "--calibrate/--no-calibrate", panel=PRIOR,
                                 help="Fit each prior's std factors on these recordings."),
        mixture: bool = option(False, "--mixture", panel=PRIOR,
                               help="One component a clip (a multiple-model prior: each particle moves by one "
                                    "recording's statistics, the filter picks which) instead of one pooled "
                                    "library."),
        regimes: bool = option(False, "--regimes", panel=PRIOR,
                               help="Two libraries in one file: a moving one (every frame, velocity on the root "
                                    "and the legs) and a standing one (the stretches where the root stays under "
                                    "0.3 m/s), chosen per track from the point clouds' speed, instead of one "
                                    "pooled library."),
        factor: FactorCriterion = option("energy", "--factor", panel=PRIOR,
                                         help="How the calibration's global std factor is chosen: energy (one-step "
                                              "energy score) or tracking (tracking error at 50 particles, "
                                              "leave-one-clip-out over CLIPS; slower; a pooled library only)."),
        velocity: VelocityScope = option("root", "--velocity", panel=PRIOR,
                                         help="DoFs with a velocity in the constant-velocity model: root (position "
                                              "and heading), all (every DoF, its damping learned) or legs (the "
                                              "root's and the legs')."),
        prior: str = prior_list_option(",".join(LIBRARY_PRIOR_ITEMS.choices), "With --evaluate: the priors, comma-separated.",
                                       items=LIBRARY_PRIOR_ITEMS),
        dynamics: Dynamics | None = option(None, "--dynamics", panel=PRIOR,
                                           show_default="constant-velocity, the library default",
                                           help="With --evaluate: the library priors' dynamics."),
        particles: str = particle_list_option("250", "With --evaluate: particles of the filter, comma-separated "
                                                     "(e.g. 50,250)."),
        settings: Settings = option("paper", "--settings", panel=FILTER,
                                    help="With --evaluate: the tracker's settings, paper (one layer, no recovery) "
                                         "or user (artrack track's; the loo study then compares the regime library "
                                         "with the clip's own variances, each with the same skin, rays and trunk "
                                         "prior)."),
        out: Path | None = out_option(None, "The library file to write (JSON); with --evaluate, the study's "
                                            "rows (JSON)."),
        attribution: list[str] | None = option(None, "--attribution", panel=OUTPUT, metavar="TEXT",
                                               help="Dataset/licence text to record in the library file "
                                                    "(repeatable)."),
        quiet: bool = quiet_option("No progress output and no summary table."),
        evaluate: Study | None = option(None, "--evaluate", panel=RUN,
                                        help="Instead of writing a library: a study (loo, calibration, seeds, "
                                             "dynamics, layers) of priors learned without each clip; --out gets "
                                             "the rows (JSON)."),
        seed: int = seed_option("Seed of the calibration's sampling."),
        seeds: str = list_option("0", "--seeds", items=SEED_ITEMS, panel=RUN, metavar="SEED,...",
                                 help="With --evaluate: the filter's seeds, comma-separated (e.g. 0,1,2,3,4)."),
        cache: Path | None = option(None, "--cache", panel=RUN, metavar="DIR",
                                    help="With --evaluate: a folder that keeps the held-out libraries for the next "
                                         "study."),
    ):
        """Learn the priors' variances, velocity model and calibration from CLIPS; write a library for
        ``artrack track --library FILE`` (with --mixture, one component a clip; with --regimes, a moving and
        a standing library)."""
        mode = "rows" if rows_file is not None else "evaluate" if evaluate is not None else "library"
        with user_errors():
            _check_mode(ctx, mode)
        if mode != "library":
            _evaluate(evaluate, clips, out, rows_file, quiet, priors=prior, particles=particles, seeds=seeds,
                      frames=frames, only=only, dynamics=dynamics, factor=factor, velocity=velocity, cache=cache,
                      settings=settings)
            return
        with user_errors():
            _learn(ctx, clips, out, calibrate, attribution, rate, seed, mixture, regimes, factor, velocity, quiet)
