"""``artrack samples``: Fig. 2 of the paper — samples of the priors drawn from one pose."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import read_motion, user_errors, write_json
from ._text import PATH_LIMIT, safe
from ._options import (INPUT, MAX_FRAMES, OUTPUT, PRIOR, SAMPLE_PRIOR_ITEMS, Solver, argument, joint_map_option,
                       option, out_option, prior_list_option, scale_units_option, seed_option)
from ..errors import ArgumentError


def samples(
    bvh: Path | None = argument(None, show_default="the built-in motion",
                                help="Clip to learn the variances from and take the pose from."),
    frame: int | None = option(None, "--frame", min=0, max=MAX_FRAMES, panel=INPUT, show_default="the middle frame",
                               help="Frame whose pose the samples start from."),
    joint_map: Path | None = joint_map_option(),
    scale_units: str | None = scale_units_option(),
    prior: str = prior_list_option("all", "Priors to draw from, comma-separated, or all (three panels).",
                                   items=SAMPLE_PRIOR_ITEMS),
    count: int = option(50, "--count", min=1, max=10_000, panel=PRIOR, help="Samples drawn from each prior."),
    scale: list[str] = option([], "--scale", panel=PRIOR, metavar="NAME=FACTOR",
                              help="A factor on an end-effector's std (spatial priors) and/or a DoF's or a point's "
                                   "DoFs' std (angular), e.g. --scale l_ankle=0.1 --scale r_ankle=0.1 "
                                   "(repeatable)."),
    solver: Solver = option("lm", "--solver", panel=PRIOR, help="Projection solver of the projected prior."),
    out: Path = out_option(..., "Figure file (PNG, PDF, SVG)."),
    json_out: Path | None = option(None, "--json-out", panel=OUTPUT, metavar="FILE",
                                   help="Also write every end-effector's sample spread, chain by chain, to this "
                                        "JSON file."),
    seed: int = seed_option("Seed of the samples."),
):
    """Draw --count samples of each prior from the pose at --frame, variances learned from the clip (Fig. 2)."""
    import numpy as np

    from ..manifold.fitting import fit_angles, model_for
    from ..core.humans import default_motion
    from ..viz.samples import chain_spreads, draw_samples, hand_spread, plot_samples
    from ..priors import make_prior, parse_scales

    with user_errors():
        from ..io.outputs import FORMATS, check_distinct, inputs_of
        from ._checks import check_writable_file

        inputs = inputs_of(**{"the clip": bvh, "--joint-map": joint_map})
        check_distinct([("--out", out), ("--json-out", json_out)])
        check_writable_file(out, inputs)
        if json_out is not None:
            check_writable_file(json_out, inputs, "--json-out")
        chosen = SAMPLE_PRIOR_ITEMS.parse(prior, "--prior")
        names = list(SAMPLE_PRIOR_ITEMS.choices) if "all" in chosen else list(dict.fromkeys(chosen))
        scales = parse_scales(scale)
        motion = read_motion(bvh, joint_map, scale_units) or default_motion()
        T = motion.n_frames
        f = T // 2 if frame is None else frame
        if not 0 <= f < T:
            raise ArgumentError(f"--frame must be in [0, {T - 1}] for this clip, got {frame}")
        model = model_for(motion)
        fit = fit_angles(motion, model)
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
        drawn = draw_samples(priors, theta0, count, rng)
        clip = bvh.name if bvh is not None else "built-in motion"
        plot_samples(model, theta0, drawn, out, title=f"{count} samples from frame {f} of {clip}")
        report = {"format": FORMATS["sample_spread"]}  # first: what marks the file as artrack's (io.outputs)
        for name, s in drawn.items():
            report[name] = {**chain_spreads(model, s), "hand_std_m": hand_spread(model, s), "n": count,
                            "frame": f, "clip": clip}
        if json_out is not None:
            write_json(json_out, report)
        hands = "  ".join(f"{k}: {v['hand_std_m'] * 100:.2f} cm" for k, v in report.items() if k != "format")
        typer.echo(f"wrote {safe(out, PATH_LIMIT)} (fit residual {fit.residual_m * 1000:.1f} mm; hand spread {hands})")


def register(app: typer.Typer) -> None:
    app.command("samples")(samples)
