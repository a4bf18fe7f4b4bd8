"""The trunk prior: how far recorded people bend and twist the torso away from the pelvis.

Why. The tracking skeleton's torso is one bone from the pelvis point to the
base of the neck (:mod:`artrack.core.humans`), and the hips sit almost on the
pelvis's left-right axis (2 cm below it on the shared recordings). Tilting the
pelvis about that axis by an angle a, while the torso bends forward by a and
both thighs turn back by a, therefore moves no skin bone but the two short
pelvis -> hip bones, and those turn about their own line: neither the point
cloud nor a spatial prior (no end-effector moves) tells the two apart. The
same holds, more weakly, for the pelvis's heading against the torso's twist
(the hips are 13 cm apart). A random walk drifts freely along such a
direction, and the tracker's body-part search follows whichever way the
noise favours: on the shared clips the estimate drifted into holding the
pelvis tilted back under a torso bent forward as much, and twisted against
the pelvis, its legs near their limits, the angles it writes to
``estimate.bvh`` wrong (docs/tracker-defaults.md, "The trunk prior").

The hips. A thigh's skin is a cylinder about the thigh itself, so the hip's
twist about the thigh (the tracking skeleton's hip ``Ry``) moves no skin until
the knee bends, and then it swings the shin sideways; the hip's abduction
(``Rz``) moves the leg sideways, which a camera beside a walker sees only in
depth, where a stereo camera 8 m away is noisiest (σ_z 11 cm). Along both the
random walk drifts, and with it the legs trade places: on the shared 8 m walk
the estimate held a hip twisted and abducted far from the truth's, its knees
bent further, so that each leg stood in the other's depth and the legs
swapped; with the prior on these four DoFs too they swap far less, and the
walk tracks better at 250 particles (docs/tracker-defaults.md, "The hips in
the trunk prior"). At 500 particles, where the legs swapped less, it costs the
walk a little: the abduction's learned mean is the training set's stance,
wider than a walker's. :func:`at_stance` centres the hips on the start pose
instead (``TrackConfig.stance = "start"``): better on the walk at 500
particles, worse on the shared clips' mean at 250, so the library's means stay
the default (docs/tracker-defaults.md, "The hips' stance"). The hips'
flexion (``Rx``), which walking and kicking move, is left to the data.

What. A static Gaussian on the angles of the spine joint (the torso relative
to the pelvis) and on the hips' abduction and twist (:data:`HIP_JOINTS`,
:data:`HIP_AXES`), learned from the library's recordings — the mean and the
standard deviation of every fitted frame, pooled (each frame at the library's
rate counts the same):

    log π(θ) = −½ Σ_k ((θ_k − μ_k) / s_k)²,   k over :func:`prior_dofs`,   s_k ≥ :data:`STD_FLOOR`

:class:`TrunkWeighted` multiplies it into the likelihood that the filter (and
its annealed layers and body-part recovery) weighs particles by, so the
posterior puts a bend where recorded people put it whenever the cloud cannot
say. The data decide wherever they can: a torso the cloud contradicts loses
far more likelihood than the prior's few nats (a bend 0.3 rad from the mean
costs 5.6 nats at a learned spread of 0.09 rad). With it the shared clips'
tracks hold the pelvis's tilt near the truth (docs/tracker-defaults.md, "The
trunk prior"). The paper's filter has no such term (its weights are the likelihood
alone): ``artrack track`` turns it on with library priors, the paper's
protocol leaves it off (:attr:`artrack.tracking.run.TrackConfig.trunk`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.euler import joint_angles, joint_axes, joint_rotation, keep_world_rotations
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["TrunkPrior", "TrunkWeighted", "TRUNK_JOINT", "HIP_JOINTS", "HIP_AXES", "STD_FLOOR", "fit_trunk",
           "pool_trunks", "trunk_dofs", "hip_dofs", "prior_dofs", "at_stance", "resplit_trunk", "resplittable"]

#: the tracking model's joint whose angles turn the torso against the pelvis
TRUNK_JOINT = "spine"
#: the joints whose rotations about :data:`HIP_AXES` the prior also weighs (this module's docstring)
HIP_JOINTS = ("l_hip", "r_hip")
#: a hip's axes the cloud hardly sees: its abduction (z) and its twist about the thigh (y); not the flexion (x)
HIP_AXES = "ZY"
#: the smallest standard deviation (rad) a learned trunk angle gets: a library of recordings in which
#: the torso never left the pelvis's line must not forbid a bend (3 degrees)
STD_FLOOR = 0.05


@dataclass(frozen=True, eq=False)
class TrunkPrior:
    """A Gaussian on the trunk joint's angles, by DoF name.

    Attributes
    ----------
    dof_names : (k,) names of the DoFs it weighs (``spine.Rx`` ...)
    mean : (k,) radians
    std : (k,) radians, each at least :data:`STD_FLOOR`
    frames : how many recorded frames it was learned from (provenance)
    """

    dof_names: tuple
    mean: np.ndarray
    std: np.ndarray
    frames: int = 0

    def __post_init__(self):
        mean = np.asarray(self.mean, dtype=np.float64).reshape(-1)
        std = np.asarray(self.std, dtype=np.float64).reshape(-1)
        names = tuple(str(n) for n in self.dof_names)
        if not names or len(mean) != len(names) or len(std) != len(names):
            raise ArgumentError(f"a trunk prior needs one mean and one std per DoF: {len(names)} names, "
                                f"{len(mean)} means, {len(std)} stds")
        if not np.all(np.isfinite(mean)):
            raise ArgumentError(f"the trunk prior's means must be finite radians, got {mean.tolist()}")
        if not (np.all(np.isfinite(std)) and np.all(std > 0)):
            raise ArgumentError(f"the trunk prior's stds must be positive radians, got {std.tolist()}")
        object.__setattr__(self, "dof_names", names)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "std", std)

    def indices(self, model: Skeleton) -> np.ndarray:
        """(k,) the positions of :attr:`dof_names` among ``model``'s DoFs."""
        missing = [n for n in self.dof_names if n not in model.dof_names]
        if missing:
            raise ArgumentError(f"skeleton {model.name!r} has no DoF {missing[0]!r} for the trunk prior")
        return np.array([model.dof_names.index(n) for n in self.dof_names], dtype=np.int64)

    def mean_of(self, names) -> np.ndarray:
        """(k,) the means (rad) of the DoFs ``names``, in their order; an :class:`ArgumentError` naming one
        this prior does not weigh."""
        missing = [n for n in names if n not in self.dof_names]
        if missing:
            raise ArgumentError(f"the trunk prior has no DoF {missing[0]!r}")
        return np.array([self.mean[self.dof_names.index(n)] for n in names], dtype=np.float64)

    def log_density(self, theta, model: Skeleton) -> np.ndarray:
        """(N,) log π(θ) up to its constant (0 at the mean) for poses ``theta`` (N, D) of ``model``."""
        arr, _ = model.check_theta(theta)
        return self._exponent(arr[:, self.indices(model)])

    def _exponent(self, angles) -> np.ndarray:
        """(N,) −½ Σ z² of the trunk's ``angles`` (N, k), in :attr:`dof_names`' order."""
        z = (angles - self.mean) / self.std
        return -0.5 * np.sum(z * z, axis=1)

    def to_json(self) -> dict:
        return {"joint": TRUNK_JOINT, "dofs": list(self.dof_names), "mean": self.mean.tolist(),
                "std": self.std.tolist(), "frames": int(self.frames), "std_floor": STD_FLOOR}

    @classmethod
    def from_json(cls, d) -> TrunkPrior:
        """From :meth:`to_json`'s dict; :class:`ArgumentError` saying what is wrong otherwise."""
        if not isinstance(d, dict) or not all(k in d for k in ("dofs", "mean", "std")):
            raise ArgumentError("the trunk prior must be an object with 'dofs', 'mean' and 'std'")
        for k in ("mean", "std"):
            v = d[k]
            if not (isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                for x in v)):
                raise ArgumentError(f"the trunk prior's {k!r} must be a list of numbers, got {v!r}")
        if not (isinstance(d["dofs"], list) and all(isinstance(n, str) for n in d["dofs"])):
            raise ArgumentError(f"the trunk prior's 'dofs' must be a list of names, got {d['dofs']!r}")
        return cls(tuple(d["dofs"]), np.array(d["mean"], float), np.array(d["std"], float),
                   int(d.get("frames", 0)))

    def describe(self) -> dict:
        """What ``metrics.json`` records: the DoFs, means and stds (rad)."""
        return {"dofs": list(self.dof_names), "mean_rad": [round(float(x), 4) for x in self.mean],
                "std_rad": [round(float(x), 4) for x in self.std], "frames": int(self.frames)}


def trunk_dofs(model: Skeleton) -> tuple:
    """The names of the trunk joint's DoFs in ``model`` (empty when it has no :data:`TRUNK_JOINT`)."""
    if TRUNK_JOINT not in model.joint_names:
        return ()
    j = model.index(TRUNK_JOINT)
    return tuple(n for n, dj in zip(model.dof_names, model.dof_joint) if dj == j)


def hip_dofs(model: Skeleton) -> tuple:
    """The names of the :data:`HIP_JOINTS`' DoFs about :data:`HIP_AXES` in ``model`` (empty when it has no
    such joints), the left hip's first."""
    out = []
    for hip in HIP_JOINTS:
        if hip not in model.joint_names:
            continue
        try:
            idx, axes, _ = joint_axes(model, model.index(hip))
        except ArgumentError:  # a hip turning about other axes than x, y, z: none of its DoFs is weighed
            continue
        out.extend(model.dof_names[n] for n, axis in zip(idx, axes) if axis in HIP_AXES)
    return tuple(out)


def prior_dofs(model: Skeleton, hips: bool = True) -> tuple:
    """The DoFs a fitted trunk prior weighs: the trunk joint's and, with ``hips``, :func:`hip_dofs` (empty
    when ``model`` has no trunk joint)."""
    trunk = trunk_dofs(model)
    return (trunk + hip_dofs(model)) if trunk and hips else trunk


def fit_trunk(model: Skeleton, thetas, hips: bool = True) -> TrunkPrior | None:
    """The trunk prior of recordings: ``thetas`` a list of (T_i, D) fitted angles of ``model`` (radians).

    It weighs :func:`prior_dofs` (the spine's and, with ``hips``, the hips' abduction and twist). Every
    frame counts the same; the std is floored at :data:`STD_FLOOR`. None when ``model`` has no trunk joint
    (another skeleton) or there are no frames.
    """
    names = prior_dofs(model, hips)
    if not names:
        return None
    idx = [model.dof_names.index(n) for n in names]
    rows = [np.asarray(t, dtype=np.float64).reshape(-1, model.n_dof)[:, idx] for t in thetas]
    X = np.concatenate(rows) if rows else np.zeros((0, len(idx)))
    X = X[np.all(np.isfinite(X), axis=1)]
    if len(X) == 0:
        return None
    return TrunkPrior(names, X.mean(axis=0), np.maximum(X.std(axis=0), STD_FLOOR), len(X))


def pool_trunks(trunks) -> TrunkPrior | None:
    """One trunk prior from several (a mixture's components; None entries skipped), each weighted by its
    :attr:`~TrunkPrior.frames`: the pooled mean and the pooled spread (within-component variance plus the
    spread of the means)."""
    pairs = [(t, float(t.frames)) for t in trunks if t is not None and t.frames > 0]
    if not pairs or any(t.dof_names != pairs[0][0].dof_names for t, _ in pairs):
        return None
    w = np.array([p[1] for p in pairs])
    w = w / w.sum()
    M = np.stack([t.mean for t, _ in pairs])
    V = np.stack([t.std ** 2 for t, _ in pairs])
    mean = w @ M
    var = w @ (V + (M - mean) ** 2)
    return TrunkPrior(pairs[0][0].dof_names, mean, np.maximum(np.sqrt(var), STD_FLOOR),
                      int(sum(t.frames for t, _ in pairs)))


def at_stance(prior: TrunkPrior, model: Skeleton, theta0) -> TrunkPrior:
    """``prior`` centred on the subject's own stance: the means of its hip DoFs (:func:`hip_dofs`) set to
    the angles of the start pose ``theta0`` (D,) radians of ``model``; the spine's means and every spread
    kept. ``prior`` itself when it weighs no hip DoF (a spine-only prior from an older file).

    Why. A library's hip means are its recordings' stance, pooled: the shared kicks and punches stand wide
    (``l_hip.Rz`` +0.20 rad over the walk's training clips), a walker's legs swing nearly parallel (its
    own means −0.03 and +0.06). Drawn towards another stance, the legs lose depth to the prior wherever
    the cloud cannot place them; the start pose, which the filter is given anyway, is this person's.
    """
    names = [n for n in hip_dofs(model) if n in prior.dof_names]
    if not names:
        return prior
    arr, single = model.check_theta(theta0, "the start pose")
    if not single:
        raise ArgumentError(f"the start pose must be one pose ({model.n_dof},), got shape {arr.shape}")
    mean = prior.mean.copy()
    for n in names:
        mean[prior.dof_names.index(n)] = arr[0, model.dof_names.index(n)]
    return replace(prior, mean=mean)


def resplittable(model: Skeleton) -> bool:
    """Whether :func:`resplit_trunk` applies to ``model``: it has a :data:`TRUNK_JOINT` hung on the root."""
    return bool(trunk_dofs(model)) and model.parents[model.index(TRUNK_JOINT)] == 0


def resplit_trunk(model: Skeleton, theta, trunk_angles) -> np.ndarray:
    """The same body with the torso's angles against the pelvis set to ``trunk_angles``: (N, D).

    The root's rotation is changed so that the torso keeps its orientation in the world, and every other
    joint hung on the root (the hips) so that it keeps its own: the torso, the arms, the head and the legs'
    bones point where they did, and only the points the root carries directly (the hips) move, by their
    offsets from the pelvis point turning. Translations and every other angle are kept; the result is
    clipped into the box. ``theta`` (N, D) or (D,) radians; ``trunk_angles`` (k,) for
    :func:`trunk_dofs`' DoFs, in their order (:meth:`TrunkPrior.mean_of`). The move along the direction the
    points cannot see (this module's docstring), which no search over one body part at a time can make:
    the root's tilt alone drags the legs along.
    """
    arr, single = model.check_theta(theta)
    if not resplittable(model):
        raise ArgumentError(f"skeleton {model.name!r} has no {TRUNK_JOINT!r} joint hung on the root to resplit")
    names = trunk_dofs(model)
    js = model.index(TRUNK_JOINT)
    target = np.asarray(trunk_angles, dtype=np.float64).reshape(-1)
    si = joint_axes(model, js)[0]
    if len(target) != len(si) or len(si) != len(names):
        raise ArgumentError(f"trunk_angles must give the {len(si)} angles of {list(names)}, got {len(target)}")
    ri = joint_axes(model, 0)[0]
    out = arr.copy()
    torso = joint_rotation(model, arr, 0) @ joint_rotation(model, arr, js)
    out[:, si] = target
    new_root = torso @ np.swapaxes(joint_rotation(model, out, js), 1, 2)
    out[:, ri] = joint_angles(model, 0, new_root, arr[:, ri])
    others = [model.joint_names[c] for c in range(1, model.n_joints)
              if model.parents[c] == 0 and c != js and joint_axes(model, c)[0].size]
    out = keep_world_rotations(model, arr, out, others)
    out = model.clip(out)
    return out[0] if single else out


class TrunkWeighted:
    """A likelihood times the trunk prior: what the filter weighs a particle by when the prior is on.

    ``log_likelihood(theta (N, D), points (K, 3)) -> (N,)`` is the wrapped likelihood's plus
    :meth:`TrunkPrior.log_density`; :attr:`data` is the likelihood itself (what a run reports per frame).
    Every other attribute (``radii``, ``tau``, ``camera_centre``, ...) is the wrapped likelihood's. It has no
    ``log_likelihood_positions``: the prior needs the angles, so the filter takes the angles path.
    """

    def __init__(self, likelihood, trunk: TrunkPrior, model: Skeleton):
        if not isinstance(trunk, TrunkPrior):
            raise TypeError(f"trunk must be a TrunkPrior, got {type(trunk).__name__}")
        self._idx = trunk.indices(model)  # fails now, not mid-filter
        self.data = likelihood
        self.trunk = trunk
        self.model = model

    def __getattr__(self, name):
        # only reached for what this class does not define itself
        if name in ("log_likelihood_positions", "data", "trunk", "model", "_idx"):
            raise AttributeError(name)
        return getattr(self.data, name)

    def __repr__(self):
        return f"TrunkWeighted({self.data!r}, dofs={list(self.trunk.dof_names)})"

    def log_likelihood(self, theta, points) -> np.ndarray:
        arr, _ = self.model.check_theta(theta)
        return np.asarray(self.data.log_likelihood(arr, points), dtype=np.float64) \
            + self.trunk._exponent(arr[:, self._idx])

    __call__ = log_likelihood
