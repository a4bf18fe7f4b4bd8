"""``artrack track`` and ``artrack demo``: the tracker on a clip, and the README's main job."""

from __future__ import annotations

from pathlib import Path

import typer

from . import _checks
from ._common import ProgressBar, joint_map_option, prior_source, read_motion, scale_units_option, user_errors
from ._config import config_extras, config_option
from ..errors import ArgumentError
from ..tracking.run import USER_LAYERS, USER_RECOVERY


#: whether the layers are partitioned (root and legs, then the rest: :func:`artrack.filter.annealed.body_partitions`)
#: by default. Measured as above (3 layers) against every DoF in every layer: walk-turn-left 8.30 against
#: 8.95 cm, run 11.38 against 13.09 (seeds 0-2), but walk 12.45 against 12.18, punch 8.35 against 7.28 and
#: wave-left-hand 7.48 against 6.69 (seed 0): an option
SIMULATED_PARTITIONED = False


def _parse_points_option(value: str):
    """--points is either K (an integer) or a recorded point-cloud file/directory."""
    try:
        k = int(value)
    except ValueError:
        return None, Path(value)
    if k < 1:
        raise ArgumentError(f"--points must be a positive number of points or a path, got {value}")
    return k, None


def _print_summary(metrics: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"artrack track: {metrics['clip']}", show_header=False)
    t.add_column("metric")
    t.add_column("value", justify="right")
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
    rows.append(("output", str(out)))
    for k, v in rows:
        t.add_row(k, str(v))
    Console(stderr=False).print(t)


def _figures(result) -> dict:
    """The run folder's figures: ``error.png`` when there is a recording to compare with."""
    if result.truth is None:
        return {}
    from ..viz.track import plot_error_curves
    return {"error.png": lambda path: plot_error_curves(result, path)}


def register(app: typer.Typer) -> None:
    @app.command("track")
    def track(
        bvh: Path | None = typer.Argument(None, help="Motion-capture clip to track (its recorded motion is the "
                                                        "ground truth). Omit with --points FILE."),
        prior: str = typer.Option("projected", "--prior", help="angular, projected, tangent or brownian."),
        particles: int = typer.Option(500, "--particles", "-n", min=1, help="Number of particles."),
        frames: int | None = typer.Option(None, "--frames", "-t", min=2, help="Track the first T frames."),
        start: int = typer.Option(0, "--start", min=0, help="Start at this frame of the clip (e.g. 1 to skip "
                                                            "the reference T-pose of CMU/cgspeed files)."),
        points: str = typer.Option("1000", "--points",
                                   help="Points per simulated frame (K), or a recorded point-cloud .npz file "
                                        "or directory to track instead of a simulated camera."),
        seed: int = typer.Option(0, "--seed", help="Seed of the filter."),
        sensor_seed: int = typer.Option(0, "--sensor-seed", help="Seed of the simulated camera."),
        fit_from: Path | None = typer.Option(None, "--fit-from", help="Learn the prior's variances from "
                                                                         "this clip instead of the library."),
        learn_from_clip: bool = typer.Option(False, "--learn-from-clip",
                                             help="The paper's protocol: learn the variances from the tracked "
                                                  "clip itself (the --init clip with --points FILE)."),
        priors_file: Path | None = typer.Option(None, "--priors", help="A prior library (artrack learn) "
                                                                         "instead of the bundled one."),
        dynamics: str | None = typer.Option(None, "--dynamics",
                                            help="random-walk or constant-velocity (library priors; default: "
                                                 "the bundled regimes' choice, random-walk for a person in "
                                                 "place and constant-velocity for one who travels; a pooled "
                                                 "library's is constant-velocity; with --points FILE and no "
                                                 "--init: random-walk for a person standing still)."),
        per_limb: bool | None = typer.Option(None, "--per-limb/--pooled",
                                          help="Library priors with a per-particle std factor on each limb, "
                                               "selected by the filter (how much this person moves each "
                                               "limb), or the pooled library as it is (default: the "
                                               "bundled regimes, which use per-limb spread for a person "
                                               "in place and a velocity on the legs for one who "
                                               "travels)."),
        init: Path | None = typer.Option(None, "--init", help="With --points FILE: the BVH giving the model, "
                                                                 "the initial pose and the variances."),
        init_frame: int = typer.Option(0, "--init-frame", min=0, help="With --init: the frame to start from."),
        solver: str | None = typer.Option(None, "--solver", help="Projection solver of the projected prior "
                                                                   "(default: lm-fast; lm = the exact one of "
                                                                   "earlier versions; steepest = the paper's)."),
        resampling: str = typer.Option("systematic", "--resampling",
                                       help="systematic, stratified, residual or multinomial."),
        ess_threshold: float = typer.Option(1.0, "--ess-threshold",
                                            help="Resample when ESS < threshold·N (1 = every frame)."),
        estimator: str = typer.Option("angles", "--estimator", help="angles (the paper's) or positions."),
        scale: list[str] | None = typer.Option(None, "--scale", help="Motion-specific std factors, "
                                                                        "e.g. l_ankle=0.1,r_ankle=0.1."),
        sigma: float = typer.Option(0.10, "--sigma", help="Likelihood noise scale σ, metres (tempered; "
                                                          "see TrackConfig)."),
        tau: float = typer.Option(0.25, "--tau", help="Likelihood distance threshold τ, metres."),
        layers: int | None = typer.Option(None, "--layers", min=1,
                                          help="Annealed layers a frame (Deutscher et al. 2000; each costs one "
                                               "more likelihood evaluation; 1 = the plain filter; default: "
                                               f"{USER_LAYERS})."),
        partitioned: bool = typer.Option(SIMULATED_PARTITIONED, "--partitioned/--all-dofs",
                                         help="With --layers > 1: the layers search the root's and legs' "
                                              "DoFs, then the others, in turn (partitioned sampling), or "
                                              "every DoF in every layer."),
        recovery: bool = typer.Option(USER_RECOVERY, "--recovery/--no-recovery",
                                      help="Every frame, search the best particle again part by part (the "
                                           "torso, then each limb) against the points and put the result in "
                                           "place of the worst particle: keeps up with limbs that move "
                                           "faster than the prior's spread (off: the paper's filter)."),
        start_velocity: bool = typer.Option(True, "--start-velocity/--no-start-velocity",
                                            help="Constant velocity: start the root's velocity from the "
                                                 "displacement of the first two clouds (two-point "
                                                 "differencing) instead of the library's zero-mean spread."),
        out: Path = typer.Option(..., "--out", "-o", help="Output run folder: created, or replaced whole when it "
                                                         "is empty or a previous run folder (anything else is "
                                                         "refused)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar, no summary."),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
        force: bool = typer.Option(False, "--force", help="Run even when the memory estimate exceeds what the "
                                                          "machine has."),
        config: Path | None = config_option(),
        skin: str = typer.Option("auto", "--skin", help="With --points FILE and no --init: half (one camera), "
                                                       "full (fused clouds) or auto (half when the file "
                                                       "carries the camera centre)."),
        max_points: int | None = typer.Option(None, "--max-points", min=50,
                                              help="With --points FILE and no --init: points a frame after "
                                                   "voxel downsampling (default 1500)."),
        up: str | None = typer.Option(None, "--up", help="With --points FILE and no --init: the up axis "
                                                         "(y, z, -y, -z; default: found from the floor or "
                                                         "the cloud's shape)."),
        depth_noise: float | None = typer.Option(None, "--depth-noise", min=0.0,
                                                 help="With --points FILE: the sensor's depth noise k (1/m; "
                                                      "sigma_z = k z^2 at depth z; a Kinect v1's is about "
                                                      "0.0016, 4 cm at 5 m). With the camera centre (the half "
                                                      "skin) and a library prior the likelihood weighs each "
                                                      "point along its ray by it. Default: the file's "
                                                      "stereo camera's when it names one (artrack simulate "
                                                      "writes it), else none. A simulated clip uses its "
                                                      "camera's."),
        rays: str = typer.Option("auto", "--rays", help="Weigh each point's residual along its camera ray by "
                                                        "the depth noise: auto (with a library prior), camera "
                                                        "(always, when the noise is known) or off (the paper's "
                                                        "distance)."),
        trunk: str = typer.Option("auto", "--trunk", help="Weigh the particles also by a Gaussian on the "
                                                          "torso's angles against the pelvis and the hips' "
                                                          "abduction and twist, learned from the recordings "
                                                          "(the cloud cannot tell a tilted pelvis under a "
                                                          "bent torso from an upright one, nor see a "
                                                          "thigh's twist): "
                                                          "auto (with a library prior that has one), on (also "
                                                          "fitted to the clip learned from) or off (the "
                                                          "paper's weights)."),
        stance: str = typer.Option("library", "--stance", help="Where the trunk prior's means of the hips' "
                                                               "abduction and twist come from: library (the "
                                                               "recordings') or start (the start pose's, the "
                                                               "subject's own stance)."),
    ):
        """Track a clip (simulated stereo camera) or a recorded point-cloud sequence; write DIR/metrics.json,
        estimate.npz, estimate.bvh, error.png and config.toml (repeat the run with --config DIR/config.toml)."""
        from ..tracking.run import TrackConfig, prepare_clip, recorded_clip, run_tracking
        from ..io.rundir import save_run
        from ..priors.learning import parse_scales

        with user_errors():
            k, points_path = _parse_points_option(points)
            if layers is None:
                layers = USER_LAYERS
            config = TrackConfig(prior=prior, particles=particles, solver=solver, resampling=resampling,
                                 ess_threshold=ess_threshold, estimator=estimator, scale=parse_scales(scale),
                                 sigma=sigma, tau=tau, layers=layers, start_velocity=start_velocity,
                                 anneal_partitioned=partitioned, recovery=recovery, rays=rays,
                                 trunk=trunk, stance=stance)
            _checks.before_tracking(out, particles, k, frames, bvh, force)  # before any work: --out, memory
            if depth_noise is not None and points_path is None:
                raise ArgumentError("--depth-noise is for recorded points (--points FILE); a simulated clip "
                                    "uses its camera's")
            if points_path is not None:
                from ..io.pointclouds import load_point_clouds
                if bvh is not None:
                    raise ArgumentError("give either a BVH clip to simulate or --points FILE, not both")
                if init is None:  # a stranger: initialise from the clouds alone
                    from ._stranger import track_stranger

                    result = track_stranger(points_path, frames, config, seed, skin, max_points, up, out, quiet,
                                            lambda n, label: ProgressBar(n, label, not quiet), fit_from=fit_from,
                                            priors_file=priors_file, dynamics=dynamics,
                                            learn_from_clip=learn_from_clip, per_limb=per_limb,
                                            depth_noise=depth_noise)
                    if not quiet:
                        _print_summary(result.metrics, out)
                    return
                seq = load_point_clouds(points_path)  # the points first: a bad file is found before any BVH is read
                init = read_motion(init, joint_map, scale_units)
                if frames is not None:
                    seq.frames = seq.frames[:frames]
                    if seq.truth is not None:
                        seq.truth = seq.truth[:frames]
                clip, learn = recorded_clip(seq, init, init_frame, depth_noise=depth_noise)
            else:
                if init is not None:
                    raise ArgumentError("--init is for recorded points (--points FILE)")
                bvh = read_motion(bvh, joint_map, scale_units)
                clip = prepare_clip(bvh, frames, points=k, sensor_seed=sensor_seed, start=start)
                learn = None
            fit_from = read_motion(fit_from, joint_map, scale_units)
            learn_from, library, dyn = prior_source(fit_from, learn_from_clip, priors_file, dynamics, learn,
                                                    per_limb=per_limb)
            _checks.before_run(clip, particles, force)  # frame time, camera, memory with the real sizes
            with ProgressBar(clip.n_frames - 1, f"tracking {clip.name}", not quiet) as bar:
                result = run_tracking(clip, config, seed, learn_from=learn_from, library=library, dynamics=dyn,
                                      progress=bar)
            save_run(out, result, clip, extras={**_figures(result), **config_extras()})
        if not quiet:
            _print_summary(result.metrics, out)

    @app.command("demo")
    def demo(
        out: Path = typer.Option(Path("demo-output"), "--out", "-o", help="Output directory."),
        particles: int = typer.Option(200, "--particles", "-n", min=1),
        frames: int = typer.Option(120, "--frames", "-t", min=2),
        bvh: Path | None = typer.Option(None, "--bvh", help="A clip instead of the built-in motion."),
        seed: int = typer.Option(0, "--seed"),
        quiet: bool = typer.Option(False, "--quiet", "-q"),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
    ):
        """Track the built-in motion with each of the three priors; print E, S and speed; plot the errors."""
        from rich.console import Console
        from rich.table import Table

        from ..tracking.run import PAPER_PRIORS, TrackConfig, prepare_clip, run_tracking
        from ..io.rundir import save_run
        from ..viz.track import plot_prior_comparison

        with user_errors():
            out.mkdir(parents=True, exist_ok=True)
            bvh = read_motion(bvh, joint_map, scale_units)
            clip = prepare_clip(bvh, frames, points=1000, sensor_seed=seed)
            results = {}
            for prior in PAPER_PRIORS:
                with ProgressBar(clip.n_frames - 1, f"{prior:>9} prior", not quiet) as bar:
                    results[prior] = run_tracking(clip, TrackConfig(prior=prior, particles=particles), seed,
                                                  progress=bar)
                save_run(out / prior, results[prior], clip, extras=_figures(results[prior]))
            plot_prior_comparison(results, out / "errors.png",
                                  title=f"{clip.name} motion, {particles} particles, {clip.n_frames} frames")
        table = Table(title=f"artrack demo — {clip.name} motion, {particles} particles, {clip.n_frames} frames")
        for col in ("prior", "error E (cm)", "smoothness S (cm)", "frames/s"):
            table.add_column(col, justify="right")
        for prior, res in results.items():
            m = res.metrics
            table.add_row(prior, f"{100 * m['error_m']:.2f}", f"{100 * m['smoothness_m']:.3f}", f"{m['fps']:.1f}")
        console = Console()
        console.print(table)
        console.print(f"figure: {out / 'errors.png'}; per-prior runs in {out}/<prior>/")
