"""artrack — articulated human-motion tracking with Gaussian-like spatial priors.

An implementation of Hauberg, Sommer & Pedersen, "Gaussian-like Spatial Priors
for Articulated Tracking" (ECCV 2010).
"""

from ._version import __version__
from .io import BVHError, Motion, read_bvh, write_bvh
from .core.kinematics import (
    end_effector_jacobian,
    end_effector_positions,
    end_effector_spread,
    forward_kinematics,
    forward_kinematics_and_jacobian,
    jacobian,
    spatial_covariance,
)
from .core.skeleton import Skeleton
from .core.humans import default_human, default_motion, ground_truth_positions, tracking_skeleton
from .filter import Estimate, Tracker
from .metrics import error, evaluate, smoothness

__all__ = [
    "__version__", "BVHError", "Motion", "Skeleton", "read_bvh", "write_bvh",
    "forward_kinematics", "forward_kinematics_and_jacobian", "jacobian",
    "end_effector_positions", "end_effector_jacobian", "spatial_covariance", "end_effector_spread",
    "default_human", "default_motion", "ground_truth_positions", "tracking_skeleton",
    "Tracker", "Estimate", "error", "smoothness", "evaluate",
]

# --- priors and projection (paper Secs. 2-3) ---
from .models.fitting import FitResult, fit_angles  # noqa: E402
from .models.priors import PRIORS, AngularPrior, ProjectedPrior, TangentPrior, make_prior  # noqa: E402
from .models.projection import ProjectionResult, project  # noqa: E402

__all__ += ["fit_angles", "FitResult", "AngularPrior", "ProjectedPrior", "TangentPrior", "PRIORS",
            "make_prior", "project", "ProjectionResult"]

# --- a start from the clouds alone (issue 10) ---
from .models.initialisation import Initialisation, initialise  # noqa: E402

__all__ += ["initialise", "Initialisation"]
