"""``artrack covariance``: the spatial spread an angular prior implies (paper Sec. 2, J Σ Jᵀ)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from ._common import dumps, read_motion, user_errors
from ._options import INPUT, MAX_FRAMES, OUTPUT, PRIOR, argument, joint_map_option, option, scale_units_option
from ..errors import ArgumentError

#: readable names of the tracking model's chains, keyed by their leaf
CHAIN_NAMES = {"head": "head", "l_wrist": "left_arm", "r_wrist": "right_arm", "l_ankle": "left_leg",
               "r_ankle": "right_leg"}


def covariance_report(bvh=None, isotropic_deg: float | None = None, frame: int = 0) -> dict:
    """Per-chain spatial std of every end-effector under an angular prior at one frame's pose.

    Variances: those of the clip's frame-to-frame changes of the fitted
    tracking-model angles (every DoF, the root's translation included), or,
    with ``isotropic_deg``, the same angle std on every rotation and none on
    the root's translation.
    """
    from ..tracking.clip import prepare_clip
    from ..core.kinematics import end_effector_spread, spatial_covariance
    from ..core.skeleton import ROTATION

    clip = prepare_clip(bvh, simulate=False)
    model = clip.model
    if not 0 <= frame < clip.n_frames:
        raise ArgumentError(f"--frame {frame} is outside the clip's {clip.n_frames} frames")
    if isotropic_deg is not None:
        if not isotropic_deg > 0:
            raise ArgumentError(f"--isotropic must be a positive angle in degrees, got {isotropic_deg}")
        var = np.where(model.dof_kind == ROTATION, np.deg2rad(isotropic_deg) ** 2, 0.0)
        source = f"isotropic {isotropic_deg:g} deg on every rotation"
    else:
        var = np.var(np.diff(clip.theta, axis=0), axis=0)
        source = "variances of the clip's frame-to-frame angle changes"
    cov = spatial_covariance(model, clip.theta[frame], var)
    std = dict(zip(model.end_effector_names, end_effector_spread(cov)))
    chains = {}
    for leaf, path in model.chains().items():
        chains[CHAIN_NAMES.get(leaf, leaf)] = [{"name": model.joint_names[j], "std_m": float(std[model.joint_names[j]])}
                                               for j in path if model.joint_names[j] in std]
    return {"clip": clip.name, "frame": frame, "variances": source, "fit_residual_m": clip.fit_residual_m,
            "chains": chains}


def register(app: typer.Typer) -> None:
    @app.command("covariance")
    def covariance(
        bvh: Path | None = argument(None, help="Clip whose variances and pose are used.",
                                    show_default="the built-in motion"),
        frame: int = option(0, "--frame", min=0, max=MAX_FRAMES, panel=INPUT, help="The pose to linearise at."),
        isotropic: float | None = option(None, "--isotropic", min=0.01, max=180.0, panel=PRIOR, metavar="DEG",
                                         help="The same angle std (degrees) on every rotation instead of the "
                                              "clip's variances."),
        json_output: bool = option(False, "--json", panel=OUTPUT, help="Print JSON instead of a table."),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
    ):
        """Each end-effector's spatial std under an angular prior, chain by chain from the pelvis outward."""
        with user_errors():
            motion = read_motion(bvh, joint_map, scale_units)
            report = covariance_report(motion, isotropic, frame)
        if json_output:
            typer.echo(dumps(report))
            return
        from rich.table import Table

        from ._text import console, markup_safe

        table = Table(title=f"spatial std under the angular prior — {markup_safe(report['clip'])}, frame {frame}\n"
                            f"({report['variances']})")
        table.add_column("chain")
        table.add_column("from the pelvis outward (std in cm)")
        for chain, items in report["chains"].items():
            table.add_row(chain, "  →  ".join(f"{markup_safe(i['name'])} {100 * i['std_m']:.2f}" for i in items))
        console().print(table)
