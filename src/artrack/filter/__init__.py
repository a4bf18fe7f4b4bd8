"""The tracking layer: the particle filter (:mod:`.tracker`) and its resampling schemes (:mod:`.resampling`)."""

from .resampling import SCHEMES, effective_sample_size, log_normalise, resample
from .tracker import DegenerateWeightsWarning, Estimate, LikelihoodLike, PriorLike, Tracker, check_options

__all__ = ["Tracker", "Estimate", "DegenerateWeightsWarning", "PriorLike", "LikelihoodLike", "check_options",
           "SCHEMES", "effective_sample_size", "log_normalise", "resample"]
