"""``artrack learn``: build a prior library (priors.json) from the user's own recordings."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import user_errors


def _print_summary(lib, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"artrack learn: {lib.n_clips} clips, {lib.provenance['frames']} frames -> {out}")
    for col in ("prior", "dynamics", "global factor", "largest point corrections"):
        t.add_column(col)
    for prior, per in lib.calibration.items():
        for dyn, cal in per.items():
            pts = sorted(cal["points"].items(), key=lambda kv: -abs(__import__("math").log(kv[1])))[:4]
            t.add_row(prior, dyn, f"{cal['factor']:g}", ", ".join(f"{k} ×{v:.2f}" for k, v in pts))
    Console().print(t)
    trunk = lib.trunk_prior
    if trunk is not None:  # the static prior on the torso against the pelvis and the hips' abduction and twist
        Console().print("trunk prior (rad): " + ", ".join(f"{n} {m:+.3f} ± {s:.3f}" for n, m, s in
                                                          zip(trunk.dof_names, trunk.mean, trunk.std)))


def _evaluate(study, clips, out, rows_file, quiet, **kw) -> None:
    """``artrack learn --evaluate STUDY``: run the study (or read ``rows_file``), print each cell's mean E and
    the paired verdicts of its kinds of run (:func:`artrack.experiments.generalise.paired_verdicts`)."""
    import json

    from ..errors import ArgumentError
    from ..experiments.generalise import check_rows, paired_verdicts, run_study, summary
    from ._common import write_json

    with user_errors():
        if rows_file is not None:
            if clips:
                raise ArgumentError("--rows summarises an earlier study: give no CLIPS with it")
            try:
                saved = json.loads(Path(rows_file).read_text())
                rows = saved["rows"]
                study = study or saved["study"]
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise ArgumentError(f"{rows_file}: not the rows of an artrack learn --evaluate study ({exc})") \
                    from None
            if saved.get("study") not in (None, study):
                raise ArgumentError(f"{rows_file} holds a {saved['study']!r} study, not {study!r}")
            check_rows(rows, rows_file)
        else:
            if not clips or out is None:
                raise ArgumentError("--evaluate needs the CLIPS and --out FILE for the rows (or --rows FILE)")
            ints = [[int(x) for x in v.split(",") if x] for v in (kw["particles"], kw["seeds"])]
            rows = run_study(study, [str(c) for c in clips], priors=tuple(kw["priors"].split(",")),
                             particles=ints[0], seeds=ints[1], frames=kw["frames"] or None, dynamics=kw["dynamics"],
                             clips=kw["only"], factor=kw["factor"], velocity=kw["velocity"], cache=kw["cache"],
                             settings=kw["settings"], progress=None if quiet else (lambda msg: typer.echo(msg, err=True)))
        verdicts = paired_verdicts(study, rows)
        if rows_file is None:
            write_json(out, {"study": study, "frames": kw["frames"] or None, "settings": kw["settings"],
                             "rows": rows, "paired": verdicts})
    for key in summary(rows):
        typer.echo(" ".join(str(k) for k in key[:5]) + f" E={100 * key[5]:.2f}cm max={100 * key[6]:.1f}cm")
    for v in verdicts:
        p = v["p_worse"] if v["difference"] > 0 else v["p_better"]
        spread = "" if v["seeds"] < 2 else f" ± {100 * v['se']:.2f}"
        typer.echo(f"{v['clip']} {v['prior']} N={v['particles']}: {v['a']} - {v['b']} = "
                   f"{100 * v['difference']:+.2f}{spread} cm over {v['seeds']} seed{'s' if v['seeds'] != 1 else ''} "
                   f"({v['a']} better in {v['a_better']}): {v['verdict']}" + ("" if v["seeds"] < 2 else f" (p = {p:.3f})"))
    if verdicts:
        worse = sum(v["verdict"] == "worse" for v in verdicts)
        typer.echo(f"{worse} of {len(verdicts)} cells worse at the one-sided 5 % level "
                   f"(about {0.05 * len(verdicts):.1f} expected by chance alone if nothing differed)")


def register(app: typer.Typer) -> None:
    @app.command("learn")
    def learn(
        clips: list[str] | None = typer.Argument(None, help="BVH recordings to learn from (any rate; "
                                                           "decimated to --rate). PATH@N starts that clip at "
                                                           "frame N (e.g. @1 to skip a reference pose)."),
        out: Path | None = typer.Option(None, "--out", "-o", help="The library file to write (JSON)."),
        calibrate: bool = typer.Option(True, "--calibrate/--no-calibrate",
                                       help="Fit each prior's std factors on these recordings."),
        attribution: list[str] | None = typer.Option(None, "--attribution",
                                                     help="Dataset/licence text to record in the file."),
        rate: float = typer.Option(30.0, "--rate", min=1.0, help="Frames per second of the library."),
        seed: int = typer.Option(0, "--seed", help="Seed of the calibration's sampling."),
        evaluate: str | None = typer.Option(None, "--evaluate",
                                            help="Instead of writing a library: a study (loo, calibration, "
                                                 "seeds, dynamics, layers) of priors learned without each clip; "
                                                 "--out gets the rows (JSON)."),
        priors: str = typer.Option("angular,projected,tangent", "--priors", help="With --evaluate."),
        particles: str = typer.Option("250", "--particles", "-n", help="With --evaluate: e.g. 50,250."),
        seeds: str = typer.Option("0", "--seeds", help="With --evaluate: e.g. 0,1,2,3,4."),
        frames: int = typer.Option(60, "--frames", "-t", min=0, help="With --evaluate: frames a run (0: the "
                                                                     "whole clips)."),
        only: list[str] | None = typer.Option(None, "--only", help="With --evaluate: track only these clips."),
        dynamics: str | None = typer.Option(None, "--dynamics", help="With --evaluate: the library priors' "
                                                                       "dynamics."),
        mixture: bool = typer.Option(False, "--mixture", help="One component a clip (a multiple-model prior: "
                                                              "each particle moves by one recording's statistics, "
                                                              "the filter picks which) instead of one pooled "
                                                              "library."),
        regimes: bool = typer.Option(False, "--regimes", help="Two libraries in one file: a moving one (every "
                                                              "frame, velocity on the root and the legs) and a "
                                                              "standing one (the stretches where the root stays "
                                                              "under 0.3 m/s), chosen per track from the point "
                                                              "clouds' speed, instead of one pooled library."),
        factor: str = typer.Option("energy", "--factor", help="How the calibration's global std factor is "
                                                             "chosen: energy (one-step energy score) or tracking "
                                                             "(tracking error at 50 particles, leave-one-clip-out "
                                                             "over CLIPS; slower)."),
        velocity: str = typer.Option("root", "--velocity", help="DoFs with a velocity in the constant-velocity "
                                                                "model: root (position and heading), all "
                                                                "(every DoF, its damping learned), legs "
                                                                "(the root's and the legs') or regimes (the "
                                                                "same as --regimes)."),
        rows_file: Path | None = typer.Option(None, "--rows", help="With --evaluate: summarise the rows of an "
                                                                   "earlier study's --out instead of tracking "
                                                                   "(no CLIPS)."),
        cache: Path | None = typer.Option(None, "--cache", help="With --evaluate: a folder that keeps the "
                                                                "held-out libraries for the next study."),
        settings: str = typer.Option("paper", "--settings", help="With --evaluate: the tracker's settings, "
                                                                 "paper (one layer, no recovery) or user "
                                                                 "(artrack track's; the loo study then "
                                                                 "compares the regime library with the clip's "
                                                                 "own variances, each with the same skin, "
                                                                 "rays and trunk prior)."),
        quiet: bool = typer.Option(False, "--quiet", "-q"),
    ):
        """Learn the priors' variances, velocity model and calibration from CLIPS; write a library for
        ``artrack track --priors FILE`` (with --mixture, one component a clip; with --regimes, a moving and
        a standing library)."""
        from ..priors.library.pooled import fit_library, prepare_training, save_library

        if evaluate is not None or rows_file is not None:
            _evaluate(evaluate, clips, out, rows_file, quiet, priors=priors, particles=particles, seeds=seeds,
                      frames=frames, only=only, dynamics=dynamics, factor=factor, velocity=velocity, cache=cache,
                      settings=settings)
            return
        with user_errors():
            from ..errors import ArgumentError
            from ..experiments.generalise import FACTOR_CRITERIA, read_from_start

            if not clips or out is None:
                raise ArgumentError("give the CLIPS to learn from and --out FILE (or --evaluate STUDY, or "
                                     "--evaluate STUDY --rows FILE to summarise an earlier study)")

            if factor not in FACTOR_CRITERIA:
                raise ArgumentError(f"--factor must be one of {', '.join(FACTOR_CRITERIA)}, got {factor!r}")
            training, motions = [], []
            for spec in clips:
                path, motion = read_from_start(spec)
                if not quiet:
                    typer.echo(f"fitting {path} ({motion.n_frames} frames, {motion.frame_rate:g} Hz)", err=True)
                training.append(prepare_training(motion, rate=rate))
                motions.append(motion)
            regimes = regimes or velocity == "regimes"  # --velocity regimes: the same two libraries
            if mixture and regimes:
                raise ArgumentError("give at most one of --mixture and --regimes")
            if regimes:
                from ..priors.library.regimes import fit_regimes, save_regimes

                if factor != "energy":
                    raise ArgumentError("--regimes calibrates by the energy score (--factor energy)")
                reg = fit_regimes(training, calibrate=calibrate, attribution=attribution or (), rate=rate, seed=seed,
                                  progress=None if quiet else (lambda msg: typer.echo(msg, err=True)))
                save_regimes(reg, out)
                if not quiet:
                    typer.echo(f"{out}: two regimes of {reg.n_clips} clips; moving: velocity on the root and the "
                               f"legs; standing: {len(reg.standing.provenance['stretches'])} stretches, "
                               f"{reg.standing.provenance['frames']} frames; the standing regime's calibration:")
                    _print_summary(reg.standing, out)
                return
            if mixture:
                from ..priors.library.mixture import fit_mixture, save_mixture
                mix = fit_mixture(training, calibrate=calibrate, attribution=attribution or (), rate=rate, seed=seed,
                                  progress=None if quiet else (lambda i, n: typer.echo(f"component {i} of {n}",
                                                                                      err=True)))
                save_mixture(mix, out)
                if not quiet:
                    typer.echo(f"{out}: a mixture of {len(mix.components)} components ({mix.n_clips} clips), "
                               f"switching {mix.switching:g} a frame")
                return
            say = None if quiet else (lambda msg: typer.echo(msg, err=True))
            lib = fit_library(training, calibrate=calibrate, attribution=attribution or (), rate=rate, seed=seed,
                              velocity=velocity, progress=say)
            if calibrate and factor == "tracking":
                from ..experiments.factor import choose_factor_by_tracking

                names = [f"{i}:{c.name}" for i, c in enumerate(training)]  # unique even for equal stems
                lib = choose_factor_by_tracking(lib, dict(zip(names, training)), dict(zip(names, motions)),
                                                dynamics=("random-walk", "constant-velocity"), progress=say)
            save_library(lib, out)
        if not quiet:
            _print_summary(lib, out)
