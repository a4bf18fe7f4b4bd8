"""The models layer: the motion priors p(θ_t | θ_{t-1}), the pose manifold, and p(Z_t | θ_t).

``priors/`` (angular, projected, tangent), ``projection`` (the constrained
least squares onto the pose manifold), ``fitting`` (angles from recorded
positions), ``likelihood`` (points to a skin of half-cylinders) and ``sensor``
(the simulated stereo camera that makes Z_t from a pose).
"""
