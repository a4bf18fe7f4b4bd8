"""Two motion regimes, moving and standing, chosen by the filter per particle (an interacting multiple model).

A library whose constant-velocity model moves the legs' DoFs too
(``fit_library(velocity="legs")``) follows a walker's swinging legs; one whose
velocity is on the root alone (``velocity="root"``, the paper's limbs as a
random walk) suits a person standing in place, whose legs barely move and
whose arms reverse. Measured (projected prior, 500 particles, libraries
without the tracked clip, one layer): the legs' velocity takes the run from
17.7 to 9.8 cm and walk-turn-left from 14.4 to 10.1 cm, but punch from 8.5 to
12.1 cm. Which regime a person is in is not known in advance, and it changes
(a person stops and starts walking).

:class:`RegimeLibrary` holds both libraries and makes a
:class:`~.mixture.MixturePrior` of two components that the filter selects
between, particle by particle (labels resampled with their particles,
switching with :data:`~.mixture.SWITCHING` a frame):

* "moving": the legs library's prior, velocity on the root and the legs;
* "standing": the root library's prior (its own variances: the limbs' motion
  as noise about the root's predicted motion), with the same velocity columns
  so that a particle keeps its root velocity across a switch — on the root
  DoFs the root library's damping, spread and noise, on the legs' DoFs damping
  0, spread 0 and noise 0: the legs' velocity is dropped on the first standing
  step and the legs move by the base prior's noise alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.skeleton import Skeleton
from ...errors import ArgumentError
from .dynamics import ConstantVelocityPrior
from .library import PriorLibrary
from .mixture import SWITCHING, MixturePrior

__all__ = ["RegimeLibrary", "standing_component", "REGIMES"]

#: the components' names, in the mixture's order
REGIMES = ("moving", "standing")


def standing_component(standing: ConstantVelocityPrior, dofs) -> ConstantVelocityPrior:
    """``standing`` (velocity on its own DoFs) with velocity columns for ``dofs`` (a superset, the moving
    component's): its own damping, spread and noise where it has them, 0 on the others."""
    dofs = np.asarray(dofs, dtype=np.int64)
    own = {int(d): j for j, d in enumerate(standing.dofs)}
    if not set(own) <= set(dofs.tolist()):
        raise ArgumentError("the standing regime's velocity DoFs must be among the moving regime's")
    pick = np.array([own.get(int(d), -1) for d in dofs])
    has = pick >= 0

    def take(v):
        return np.where(has, np.asarray(v)[np.maximum(pick, 0)], 0.0)

    return ConstantVelocityPrior(standing.base, dofs, take(standing.damping), take(standing.spread),
                                 take(standing.noise))


@dataclass(frozen=True)
class RegimeLibrary:
    """A moving (legs' velocity) and a standing (root velocity) library of one skeleton; see the module
    docstring. ``make_prior`` gives a two-component :class:`~.mixture.MixturePrior` (constant velocity)
    or, for the random walk, the standing library's prior alone (neither has a velocity then)."""

    moving: PriorLibrary
    standing: PriorLibrary
    switching: float = SWITCHING

    def __post_init__(self):
        for name in ("moving", "standing"):
            if not isinstance(getattr(self, name), PriorLibrary):
                raise TypeError(f"{name} must be a PriorLibrary, got {type(getattr(self, name)).__name__}")
        if self.moving.dof_names != self.standing.dof_names or \
                self.moving.end_effector_names != self.standing.end_effector_names:
            raise ArgumentError("the moving and standing libraries were learned on different skeletons")
        if not np.isclose(self.moving.frame_time, self.standing.frame_time):
            raise ArgumentError("the moving and standing libraries have different frame times")

    @property
    def frame_time(self) -> float:
        return self.standing.frame_time

    @property
    def source(self) -> str:
        return f"regimes(moving={self.moving.source}, standing={self.standing.source})"

    def check_model(self, model: Skeleton) -> None:
        self.moving.check_model(model)
        self.standing.check_model(model)

    def make_prior(self, name: str, model: Skeleton, *, dynamics: str = "random-walk", **kw):
        """The two-regime prior ``name`` for ``model`` (keywords as :meth:`PriorLibrary.make_prior`)."""
        if dynamics == "random-walk":
            return self.standing.make_prior(name, model, dynamics=dynamics, **kw)
        if kw.get("adaptive"):
            raise ArgumentError("the two-regime prior does not adapt (give adaptive=False)")
        moving = self.moving.make_prior(name, model, dynamics=dynamics, **kw)
        standing = self.standing.make_prior(name, model, dynamics=dynamics, **kw)
        if not (isinstance(moving, ConstantVelocityPrior) and isinstance(standing, ConstantVelocityPrior)):
            raise ArgumentError("the two-regime prior needs constant-velocity priors from both libraries")
        return MixturePrior([moving, standing_component(standing, moving.dofs)], switching=self.switching,
                            names=list(REGIMES))
