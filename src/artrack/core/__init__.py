"""The core layer: the kinematic skeleton, forward kinematics and its Jacobian, the built-in human.

Nothing here knows about priors, likelihoods or files; every algorithm is a
pure function of an immutable :class:`~artrack.core.skeleton.Skeleton` and
batched NumPy arrays.
"""
