"""``artrack track`` and ``artrack demo``: the tracker on a clip, and the README's main job."""

from __future__ import annotations

from pathlib import Path

import typer

from . import _checks
from ._common import ProgressBar, debug_enabled, joint_map_option, read_motion, scale_units_option, user_errors
from ._config import config_extras, config_option
from ._follow import crop_option, follow_option, fps_option, idle_option
from ._people import people_line, person_option, person_problem
from ._text import MESSAGE_LIMIT, PATH_LIMIT, console, markup_safe, safe
from .sensor import cameras_option
from ._options import (FILTER, INPUT, MAX_FRAMES, OUTPUT, PRIOR, SENSOR, argument, choice_option, force_option,
                       frames_option, option, out_option, particles_option, quiet_option, seed_option,
                       sensor_seed_option, sim_points_option)
from ..errors import ArgumentError
from ..tracking.config import DYNAMICS_CHOICES, HEADS, PRECISIONS, PRIOR_NAMES, RAYS, STANCES, TRUNKS, TrackConfig
from ..tracking.frames import FRAMES
from ..initialisation.person import DEFAULT_MAX_POINTS
from ..tracking.pipeline import SIMULATED_POINTS

#: the defaults, from the one place they are set (``TrackConfig()`` is what ``artrack track`` runs)
D = TrackConfig()
PRIORS = PRIOR_NAMES
SKINS = ("auto", "half", "full")
UPS = ("y", "z", "-y", "-z")
SPREADS = ("auto", "per-limb", "pooled")
SOLVERS = ("lm-fast", "lm", "steepest")
RESAMPLING = ("systematic", "stratified", "residual", "multinomial")
ESTIMATORS = ("angles", "positions")


def _choice(values, default, flag: str, help: str, panel: str):  # noqa: A002
    """An option that takes one of ``values`` (:func:`~artrack.cli._options.choice_option`: checked as it is
    parsed, from the flags or a --config file, on every input path)."""
    return choice_option(values, default, flag, help=help, panel=panel)


def _for_stranger_only(bvh, init, skin: str, up, max_points) -> None:
    """--skin, --up and --max-points describe clouds tracked without a recording; say so elsewhere."""
    if bvh is None and init is None:
        return
    where = "a BVH clip" if bvh is not None else "--init"
    for flag, given in (("--skin", skin != "auto"), ("--up", up is not None), ("--max-points", max_points is not None)):
        if given:
            raise ArgumentError(f"{flag} is for --points FILE without --init (clouds alone), not with {where}")


def _print_summary(metrics: dict, out: Path) -> None:
    """The run's numbers as a table; the clip's name and the output path print as text, never as markup."""
    from rich.table import Table

    t = Table(title=f"artrack track: {markup_safe(metrics['clip'])}", show_header=False)
    t.add_column("metric")
    t.add_column("value", justify="right", overflow="fold")  # a long output path wraps, never loses its end
    rows = [("prior", metrics["prior"]), ("prior source", f"{metrics.get('prior_source')} "
                                                          f"({metrics.get('dynamics')})"),
            ("particles", metrics["particles"]), ("frames", metrics["frames"])]
    if metrics.get("error_m") is not None:
        rows.append(("error E", f"{100 * metrics['error_m']:.2f} cm"))
    rows += [("smoothness S", f"{100 * metrics['smoothness_m']:.3f} cm"),
             ("speed", f"{metrics['fps']:.1f} frames/s ({1e3 * metrics['seconds_per_frame']:.1f} ms/frame)"),
             ("mean ESS", f"{metrics['mean_ess']:.1f}")]
    if metrics.get("fit_share") is not None:
        rows += [("fit: points within 3 cm", f"{100 * metrics['fit_share']:.1f} %"),
                 ("fit: mean distance", f"{100 * metrics['fit_distance_m']:.1f} cm"),
                 ("lost frames", str(len(metrics.get("lost_frames", []))))]
    from ..simulation.rig import describe_cameras  # where the simulated cameras stand, one row each

    rows += [tuple(line.split(" at ", 1)) for line in describe_cameras(metrics.get("camera_placement") or {})]
    rows.append(("output", str(out)))
    for k, v in rows:
        t.add_row(k, markup_safe(v, PATH_LIMIT))
    console().print(t)
    if people_line(metrics) is not None:  # how many people the clouds hold, which one was tracked
        console().print(markup_safe(people_line(metrics), MESSAGE_LIMIT))


def _figures(result, failed: list) -> dict:
    """The run folder's figures: ``error.png`` when there is a recording to compare with.

    A figure is a by-product of the run: one that cannot be drawn is left out of the folder, and what went
    wrong is added to ``failed`` (said by :func:`_say_failed` once the run is saved), never the reason the
    tracked run is lost (with ``--debug`` it raises, with its traceback).
    """
    if result.truth is None:
        return {}
    from ..viz.track import plot_error_curves

    def draw(path):
        try:
            plot_error_curves(result, path)
        except Exception as exc:  # noqa: BLE001  (any failure of the plotting library: the run is kept)
            if debug_enabled():
                raise
            failed.append(f"{Path(path).name} ({type(exc).__name__}: {exc})")
    return {"error.png": draw}


def _say_failed(failed: list, out: Path) -> None:
    """One warning line a figure that could not be drawn; the run itself is saved."""
    for what in failed:
        typer.secho(f"warning: the run is saved in {safe(out, PATH_LIMIT)}, without its figure "
                    f"{safe(what, MESSAGE_LIMIT)}", fg=typer.colors.YELLOW, err=True)


def register(app: typer.Typer) -> None:
    @app.command("track")
    def track(
        bvh: Path | None = argument(None, help="Motion-capture clip (BVH) to track with the simulated camera (its "
                                               "recorded motion is the ground truth). Omit with --points."),
        points: Path | None = option(None, "--points", panel=INPUT, metavar="PATH",
                                     help="Recorded point clouds to track instead of a simulated camera: an .npz "
                                          "file, a RealSense .bag/.db3 recording, a .ply/.npy/.pcd file or a "
                                          "folder of .ply/.npy/.pcd files or depth PNGs."),
        # the sensor options (issue 31; cli/_follow.py): live folders, frame rate, crop box
        follow: bool = follow_option(),
        idle: float | None = idle_option(),
        fps: float | None = fps_option(),
        crop: str | None = crop_option(),
        # which of several people (issue 31 item 7; cli/_people.py)
        person: str = person_option(),
        init: Path | None = option(None, "--init", panel=INPUT, metavar="BVH",
                                   show_default="the person is found in the clouds",
                                   help="With --points: a BVH giving the model, the start pose (and with "
                                        "--learn-from-clip the variances)."),
        init_frame: int = option(0, "--init-frame", min=0, max=MAX_FRAMES, panel=INPUT,
                                 help="With --init: the frame to start from."),
        frames: int | None = frames_option(None, "Track the first T frames.", show_default="all"),
        start: int = option(0, "--start", min=0, max=MAX_FRAMES, panel=INPUT,
                            help="Start at this frame of the clip (e.g. 1 to skip the reference T-pose of "
                                 "CMU/cgspeed files)."),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
        up: str | None = choice_option(UPS, None, "--up", panel=INPUT,
                                       show_default="found from the floor or the cloud's shape",
                                       help="With --points and no --init: the up axis of the clouds."),
        max_points: int | None = option(None, "--max-points", min=50, max=100_000, panel=INPUT,
                                        show_default=str(DEFAULT_MAX_POINTS),
                                        help="With --points and no --init: points a frame after voxel "
                                             "downsampling."),
        sim_points: int = sim_points_option(SIMULATED_POINTS, "Points a frame of the simulated camera (a BVH "
                                                              "clip)."),
        sensor_seed: int = sensor_seed_option(),
        # the simulated cameras (issue 31 item 5; cli/sensor.py): how many film a BVH clip
        cameras: str = cameras_option(),
        depth_noise: float | None = option(None, "--depth-noise", min=0.0, max=1.0, panel=SENSOR,
                                           show_default="the file's camera's when it names one, else none",
                                           help="With --points: the sensor's depth-noise constant k (1/m; "
                                                "sigma_z = k z^2; a Kinect v1's is about 0.0016)."),
        skin: str = _choice(SKINS, "auto", "--skin", "With --points and no --init: half (one camera), full "
                                                     "(fused clouds) or auto (half when the file carries the "
                                                     "camera centre).", SENSOR),
        prior: str = _choice(PRIORS, D.prior, "--prior", "The motion prior.", PRIOR),
        library: Path | None = option(None, "--library", panel=PRIOR, metavar="FILE",
                                      show_default="the bundled regime library",
                                      help="A prior library file (artrack learn) instead of the bundled one."),
        learn_from_clip: bool = option(False, "--learn-from-clip", panel=PRIOR,
                                       help="The paper's protocol: learn the variances from the tracked clip "
                                            "itself (the --init clip with --points)."),
        fit_from: Path | None = option(None, "--fit-from", panel=PRIOR, metavar="BVH",
                                       help="Learn the variances from this BVH clip instead of a library."),
        dynamics: str = _choice(("auto",) + DYNAMICS_CHOICES, "auto", "--dynamics",
                                "Library priors: auto (the library's choice: for the bundled regimes, the random "
                                "walk for a person in place and constant velocity for one who travels), "
                                "random-walk or constant-velocity.", PRIOR),
        spread: str = _choice(SPREADS, "auto", "--limb-spread",
                              "Library priors: per-limb (a per-particle std factor on each limb, selected by the "
                              "filter), pooled (the pooled library as it is) or auto (the bundled regimes, which "
                              "choose per regime).", PRIOR),
        scale: list[str] | None = typer.Option(None, "--scale", help="Motion-specific std factors, "
                                                                        "e.g. l_ankle=0.1,r_ankle=0.1.",
                                               rich_help_panel=PRIOR),
        solver: str = _choice(SOLVERS, D.solver, "--solver", "Projection solver of the projected prior (lm = "
                                                              "the exact one; steepest = the paper's).", PRIOR),
        trunk: str = _choice(TRUNKS, D.trunk, "--trunk",
                             "Weigh the particles also by a Gaussian on the torso's angles against the pelvis and "
                             "the hips' abduction and twist: auto (with a library prior that has one), on (also "
                             "fitted to the clip learned from) or off (the paper's weights).", PRIOR),
        stance: str = _choice(STANCES, D.stance, "--stance", "Where the trunk prior's hip means come from: "
                                                             "library (the recordings') or start (the start "
                                                             "pose's).", PRIOR),
        start_velocity: bool = typer.Option(D.start_velocity, "--start-velocity/--no-start-velocity",
                                            help="Constant velocity: start the root's velocity from the "
                                                 "displacement of the first two clouds.",
                                            rich_help_panel=PRIOR),
        particles: int = particles_option(D.particles),
        layers: int = typer.Option(D.layers, "--layers", min=1, max=20,
                                   help="Annealed layers a frame (each costs one more likelihood evaluation; "
                                        "1 = the paper's filter).", rich_help_panel=FILTER),
        partitioned: bool = typer.Option(D.anneal_partitioned, "--partitioned/--all-dofs",
                                         help="With --layers > 1: the layers search the root's and legs' DoFs, "
                                              "then the others (partitioned sampling), or every DoF in every "
                                              "layer.", rich_help_panel=FILTER),
        recovery: bool = typer.Option(D.recovery, "--recovery/--no-recovery",
                                      help="Every frame, search the best particle again part by part against "
                                           "the points and put the result in place of the worst particle (off: "
                                           "the paper's filter).", rich_help_panel=FILTER),
        resampling: str = _choice(RESAMPLING, D.resampling, "--resampling", "Resampling scheme.", FILTER),
        ess_threshold: float = typer.Option(D.ess_threshold, "--ess-threshold", min=1e-6, max=1.0,
                                            help="Resample when ESS < threshold x N (1 = every frame).",
                                            rich_help_panel=FILTER),
        estimator: str = _choice(ESTIMATORS, D.estimator, "--estimator", "angles (the paper's weighted mean of "
                                                                         "the angles) or positions.", FILTER),
        sigma: float = typer.Option(D.sigma, "--sigma", min=1e-4, max=10.0,
                                    help="Likelihood noise scale sigma, metres (tempered; see TrackConfig).",
                                    rich_help_panel=FILTER),
        tau: float = typer.Option(D.tau, "--tau", min=1e-4, max=10.0,
                                  help="Likelihood distance threshold tau, metres.", rich_help_panel=FILTER),
        rays: str = _choice(RAYS, D.rays, "--rays", "Weigh each point's residual along its camera ray by the "
                                                    "depth noise: auto (with a library prior), camera (always, "
                                                    "when the noise is known) or off (the paper's distance).",
                            FILTER),
        precision: str = _choice(PRECISIONS, D.precision, "--precision",
                                 "The likelihood kernel's arithmetic: auto (single with a library prior, double "
                                 "when learned from the clip: the paper's), single (float32 distances, about twice "
                                 "as fast) or double.", FILTER),
        head: str = _choice(HEADS, D.head, "--head", "The skin's head: auto (measured from the first cloud with "
                                                     "a library prior), joint (the paper's: ends at the head "
                                                     "point) or measured.", FILTER),
        seed: int = seed_option("Seed of the filter (and of the start from the clouds)."),
        # not --frame: that name is a frame's index in the other commands (one type a name, tests/cli/test_options)
        output_frame: str = _choice(FRAMES, D.frame, "--output-frame",
                                    "With --points and no --init: the frame of the outputs: input (the clouds' own) "
                                    "or canonical (the tracker's, +Y up); both store the transform between them.",
                                    OUTPUT),
        out: Path = out_option(..., "Output run folder: created, or replaced whole when it is empty or a previous "
                                    "run folder (anything else is refused)."),
        quiet: bool = quiet_option("No progress bar, no summary."),
        force: bool = force_option(),
        config: Path | None = config_option(),
    ):
        """Track a BVH clip (simulated stereo camera) or recorded point clouds; write DIR/metrics.json,
        estimate.npz, estimate.bvh, error.png and config.toml (repeat the run with --config DIR/config.toml)."""
        from ..io.rundir import save_run
        from ..priors.learning import parse_scales
        from ..tracking.pipeline import clip_for, track_clip

        with user_errors():
            if bvh is None and points is None:
                raise ArgumentError("give a BVH clip to track (artrack track CLIP.bvh) or recorded point clouds "
                                    "(--points FILE); `artrack demo` tracks the built-in motion")
            if bvh is not None and points is not None:
                raise ArgumentError("give either a BVH clip to simulate or --points FILE, not both")
            if bvh is not None:  # clouds or an image given as the clip: say --points (cli/_advice.py)
                from ._advice import clip_mistake

                advice = clip_mistake(bvh)
                if advice is not None:
                    raise ArgumentError(advice)
            if init is not None and points is None:
                raise ArgumentError("--init is for recorded points (--points FILE)")
            if depth_noise is not None and points is None:
                raise ArgumentError("--depth-noise is for recorded points (--points FILE); a simulated clip "
                                    "uses its camera's")
            _for_stranger_only(bvh, init, skin, up, max_points)
            if person_problem(person, points, init) is not None:
                raise ArgumentError(person_problem(person, points, init))
            if points is not None and cameras != "auto":  # the simulated cameras film a BVH clip only
                raise ArgumentError("--cameras is for a BVH clip (the simulated cameras), not with --points")
            from ._follow import parse_crop, sensor_options_problem

            problem = sensor_options_problem(points, bvh, init, follow, idle, fps, crop, fit_from, learn_from_clip)
            if problem is not None:
                raise ArgumentError(problem)
            box = None if crop is None else parse_crop(crop)
            if sum([fit_from is not None, learn_from_clip, library is not None]) > 1:
                raise ArgumentError("give at most one of --fit-from, --learn-from-clip and --library")
            cfg = TrackConfig(prior=prior, particles=particles, solver=solver, resampling=resampling,
                              ess_threshold=ess_threshold, estimator=estimator, scale=parse_scales(scale),
                              sigma=sigma, tau=tau, layers=layers, start_velocity=start_velocity,
                              anneal_partitioned=partitioned, recovery=recovery, rays=rays, precision=precision, head=head,
                              trunk=trunk, stance=stance,
                              library="clip" if learn_from_clip else (str(library) if library else "default"),
                              dynamics=None if dynamics == "auto" else dynamics,
                              per_limb={"auto": None, "per-limb": True, "pooled": False}[spread], frame=output_frame)
            from ..io.outputs import inputs_of

            inputs = inputs_of(**{"the clip": bvh, "--points": points, "--init": init, "--fit-from": fit_from,
                                  "--library": library, "--joint-map": joint_map})
            _checks.before_tracking(out, particles, sim_points if points is None else None, frames, bvh, force,
                                    inputs)
            fit = read_motion(fit_from, joint_map, scale_units) if fit_from is not None else None
            if points is not None and follow:  # a live folder (cli/_follow.py)
                from ._follow import track_follow

                result = track_follow(points, out, cfg, seed, skin=skin, up=up, max_points=max_points,
                                      depth_noise=depth_noise, frames=frames, idle=idle, fps=fps, crop=crop,
                                      quiet=quiet, person=person)
                if not quiet:
                    _print_summary(result.metrics, out)
                return
            if points is not None:
                from ..io.pointclouds import load_point_clouds

                if init is None:  # a stranger: initialise from the clouds alone
                    from ._stranger import track_stranger

                    result = track_stranger(points, frames, cfg, seed, skin, max_points, up, out, quiet,
                                            lambda n, label: ProgressBar(n, label, not quiet), fit_from=fit,
                                            depth_noise=depth_noise, crop=box, fps=fps, person=person)
                    if not quiet:
                        _print_summary(result.metrics, out)
                    return
                from ..tracking.points import track_recorded

                seq = load_point_clouds(points, crop=box, fps=fps)  # the points first: a bad file is found before any BVH is read
                start_motion = read_motion(init, joint_map, scale_units)
                with ProgressBar(max(len(seq.frames[:frames] if frames else seq.frames) - 1, 1),
                                 f"tracking {Path(str(points)).stem}", not quiet) as bar:
                    result, clip = track_recorded(seq, start_motion, config=cfg, seed=seed, init_frame=init_frame,
                                                  frames=frames, fit_from=fit, depth_noise=depth_noise,
                                                  progress=bar)
            else:
                clip = clip_for(read_motion(bvh, joint_map, scale_units), frames=frames, start=start,
                                points=sim_points, sensor_seed=sensor_seed, cameras=cameras)
                _checks.before_run(clip, particles, force)  # frame time, camera, memory with the real sizes
                with ProgressBar(clip.n_frames - 1, f"tracking {clip.name}", not quiet) as bar:
                    result = track_clip(clip, config=cfg, seed=seed, fit_from=fit, progress=bar)
            failed = []
            save_run(out, result, clip, extras={**_figures(result, failed), **config_extras()})
        _say_failed(failed, out)
        if not quiet:
            _print_summary(result.metrics, out)

    @app.command("demo")
    def demo(
        bvh: Path | None = argument(None, help="A BVH clip to track.", show_default="the built-in motion"),
        frames: int = frames_option(120, "Track the first T frames."),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
        particles: int = particles_option(200),
        out: Path = out_option(Path("demo-output"), "Output folder (one run folder a prior, and errors.png)."),
        quiet: bool = quiet_option("No progress bars."),
        seed: int = seed_option("Seed of the filter and of the simulated camera."),
    ):
        """Track the built-in motion with each of the paper's three priors in the paper's filter
        (TrackConfig.paper: variances learned from the motion); print E, S and speed; plot the errors."""
        from rich.table import Table

        from ..tracking.config import PAPER_PRIORS
        from ..tracking.clip import prepare_clip
        from ..tracking.run import run_tracking
        from ..io.rundir import save_run
        from ..viz.track import plot_prior_comparison

        with user_errors():
            from ..io.outputs import claim_folder, inputs_of

            if bvh is not None:  # clouds or an image given as the clip (cli/_advice.py)
                from ._advice import clip_mistake

                advice = clip_mistake(bvh)
                if advice is not None:
                    raise ArgumentError(advice)
            _checks.check_demo_out(out, PAPER_PRIORS, inputs_of(**{"the clip": bvh, "--joint-map": joint_map}))
            bvh = read_motion(bvh, joint_map, scale_units)
            clip = prepare_clip(bvh, frames, points=1000, sensor_seed=seed)
            claim_folder(out, "demo", _checks.demo_writes(PAPER_PRIORS))  # the manifest before the files
            results = {}
            for prior in PAPER_PRIORS:
                with ProgressBar(clip.n_frames - 1, f"{prior:>9} prior", not quiet) as bar:
                    results[prior] = run_tracking(clip, TrackConfig.paper(prior=prior, particles=particles), seed,
                                                  progress=bar)
                failed = []
                save_run(out / prior, results[prior], clip, extras=_figures(results[prior], failed))
                _say_failed(failed, out / prior)
            plot_prior_comparison(results, out / "errors.png",
                                  title=f"{clip.name} motion, {particles} particles, {clip.n_frames} frames")
        table = Table(title=f"artrack demo — {markup_safe(clip.name)} motion, {particles} particles, "
                            f"{clip.n_frames} frames")
        for col in ("prior", "error E (cm)", "smoothness S (cm)", "frames/s"):
            table.add_column(col, justify="right")
        for prior, res in results.items():
            m = res.metrics
            table.add_row(prior, f"{100 * m['error_m']:.2f}", f"{100 * m['smoothness_m']:.3f}", f"{m['fps']:.1f}")
        con = console()
        con.print(table)
        con.print(f"figure: {markup_safe(out / 'errors.png', PATH_LIMIT)}; per-prior runs in "
                  f"{markup_safe(out, PATH_LIMIT)}/<prior>/")
