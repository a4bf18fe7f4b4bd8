"""``artrack samples``: Fig. 2 of the paper — samples of the priors drawn from one pose."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import joint_map_option, read_motion, scale_units_option, user_errors, write_json
from ..errors import ArgumentError

PRIOR_CHOICES = ("angular", "projected", "tangent", "all")


def samples(
    prior: str = typer.Option("all", "--prior", help="angular, projected, tangent or all (three panels)."),
    n: int = typer.Option(50, "--n", help="Samples per prior."),
    bvh: Path | None = typer.Option(None, "--bvh", help="Clip to learn variances from and take the pose "
                                       "from (default: the built-in motion)."),
    frame: int | None = typer.Option(None, "--frame", help="Frame whose pose the samples start from "
                                        "(default: the middle frame)."),
    out: Path = typer.Option(..., "--out", help="Figure file (PNG, PDF, SVG)."),
    json_path: Path | None = typer.Option(None, "--json", help="Write every end-effector's sample "
                                             "spread, chain by chain, to this JSON file."),
    scale: list[str] = typer.Option([], "--scale", help="NAME=FACTOR multiplying an end-effector's std "
                                    "(spatial priors) and/or a DoF's or a point's DoFs' std (angular), e.g. "
                                    "--scale l_ankle=0.1 --scale r_ankle=0.1. Repeatable."),
    solver: str = typer.Option("lm", "--solver", help="Projection solver: lm, lm-fast or steepest."),
    seed: int = typer.Option(0, "--seed", help="Random seed."),
    joint_map: Path | None = joint_map_option(),
    scale_units: str | None = scale_units_option(),
):
    """Draw N samples of each prior from the pose at FRAME, variances learned from the clip (Fig. 2)."""
    import numpy as np

    from ..manifold.fitting import fit_angles, model_for
    from ..core.humans import default_motion
    from ..viz.samples import chain_spreads, draw_samples, hand_spread, plot_samples
    from ..priors import make_prior, parse_scales

    with user_errors():
        if prior not in PRIOR_CHOICES:
            raise ArgumentError(f"--prior must be one of {', '.join(PRIOR_CHOICES)}, got {prior!r}")
        if n < 1:
            raise ArgumentError(f"--n must be at least 1, got {n}")
        scales = parse_scales(scale)
        motion = read_motion(bvh, joint_map, scale_units) if bvh is not None else default_motion()
        T = motion.n_frames
        f = T // 2 if frame is None else frame
        if not 0 <= f < T:
            raise ArgumentError(f"--frame must be in [0, {T - 1}] for this clip, got {frame}")
        model = model_for(motion)
        fit = fit_angles(motion, model)
        names = ["angular", "projected", "tangent"] if prior == "all" else [prior]
        # --scale names: DoFs or points with DoFs for the angular prior, end-effectors for the spatial ones
        has_dofs = {p for p, sl in zip(model.joint_names, model.dof_slices) if sl.stop > sl.start}
        ang_scales = {k: v for k, v in scales.items() if k in model.dof_names or k in has_dofs}
        sp_scales = {k: v for k, v in scales.items() if k in model.end_effector_names}
        unknown = set(scales) - set(ang_scales) - set(sp_scales)
        if unknown:
            raise ArgumentError(f"--scale: unknown names {sorted(unknown)}; end-effectors are "
                             f"{list(model.end_effector_names)}")
        priors = {}
        for name in names:
            kw = {"fit": fit} if name == "angular" else ({"solver": solver} if name == "projected" else {})
            priors[name] = make_prior(name, motion=motion, model=model,
                                      scales=ang_scales if name == "angular" else sp_scales, **kw)
        rng = np.random.default_rng(seed)
        theta0 = fit.theta[f]
        drawn = draw_samples(priors, theta0, n, rng)
        clip = bvh.name if bvh is not None else "built-in motion"
        plot_samples(model, theta0, drawn, out, title=f"{n} samples from frame {f} of {clip}")
        report = {}
        for name, s in drawn.items():
            report[name] = {**chain_spreads(model, s), "hand_std_m": hand_spread(model, s), "n": n,
                            "frame": f, "clip": clip}
        if json_path is not None:
            write_json(json_path, report)
        hands = "  ".join(f"{k}: {v['hand_std_m'] * 100:.2f} cm" for k, v in report.items())
        typer.echo(f"wrote {out} (fit residual {fit.residual_m * 1000:.1f} mm; hand spread {hands})")


def register(app: typer.Typer) -> None:
    app.command("samples")(samples)
