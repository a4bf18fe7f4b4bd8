"""artrack — articulated human-motion tracking with Gaussian-like spatial priors.

An implementation of Hauberg, Sommer & Pedersen, "Gaussian-like Spatial Priors
for Articulated Tracking" (ECCV 2010). The package is layered (imports point
downward only, enforced by the import-linter contract in ``pyproject.toml``):

``cli`` (the command line) · ``viz`` (figures, videos, the viewer) · ``bench``
    → ``experiments`` (the sweep, the study, the paper's claims, statistics)
    → ``tracking`` (the one pipeline: presets, a recording, clouds, live)
    → ``filter`` (the particle filter, annealed layers, recovery) · ``initialisation`` (θ_0 from clouds) · ``metrics``
    → ``search`` (the annealed pose searches)
    → ``priors`` (the paper's priors; ``state``, ``library``) · ``observation`` (skin, likelihood) ·
      ``simulation`` (the simulated camera and body)
    → ``manifold`` (projection onto the pose manifold, fitting)
    → ``io`` (BVH, point clouds, run folders) → ``core`` (skeleton, kinematics, the built-in human) → ``errors``

This module is the public API: everything a user needs, importable as ``artrack.<name>``.
"""

from ._version import __version__
from .core.builder import SkeletonBuilder
from .core.humans import default_human, default_motion, ground_truth_positions, tracking_skeleton
from .core.kinematics import (
    end_effector_jacobian,
    end_effector_positions,
    end_effector_spread,
    forward_kinematics,
    forward_kinematics_and_jacobian,
    jacobian,
    spatial_covariance,
)
from .core.motion import Motion
from .core.skeleton import Skeleton
from .errors import (
    ArgumentError,
    ArtrackError,
    BVHError,
    BVHWarning,
    ConfigError,
    PointCloudError,
    RunDirError,
    SkeletonError,
    SweepError,
    SweepSettingsError,
)
from .filter import Estimate, Tracker
from .tracking import (PointStream, TrackConfig, TrackResult, track_clip, track_points, track_recorded,
                       tracker_from_points)
from .io import read_bvh, write_bvh
from .io.export import export_run
from .metrics import error, evaluate, smoothness
from .manifold.fitting import FitResult, fit_angles
from .initialisation.start import Initialisation, initialise
from .priors import PRIORS, AngularPrior, ProjectedPrior, TangentPrior, make_prior
from .manifold.projection import ProjectionResult, project

__all__ = [
    "__version__",
    # core
    "Skeleton", "SkeletonBuilder", "Motion", "forward_kinematics", "forward_kinematics_and_jacobian", "jacobian",
    "end_effector_positions", "end_effector_jacobian", "spatial_covariance", "end_effector_spread",
    "default_human", "default_motion", "ground_truth_positions", "tracking_skeleton",
    # errors
    "ArtrackError", "ArgumentError", "SkeletonError", "BVHError", "BVHWarning", "PointCloudError", "RunDirError",
    "SweepError", "SweepSettingsError", "ConfigError",
    # io
    "read_bvh", "write_bvh", "export_run",
    # models
    "fit_angles", "FitResult", "AngularPrior", "ProjectedPrior", "TangentPrior", "PRIORS", "make_prior",
    "project", "ProjectionResult", "initialise", "Initialisation",
    # tracking
    "Tracker", "Estimate", "error", "smoothness", "evaluate",
    # the pipeline: a recording, clouds alone, clouds from a known start, live
    "TrackConfig", "TrackResult", "track_clip", "track_points", "track_recorded", "tracker_from_points",
    "PointStream",
]
