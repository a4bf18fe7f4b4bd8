"""The options the commands share: one name, one type, one range, one help panel each (issue 30).

Conventions (``tests/cli/test_options.py`` checks them on every command):

* the same long name means the same thing everywhere, with the same type:
  ``-n/--particles`` (particles of the filter; a comma-separated list where a
  command runs several), ``-t/--frames``, ``-o/--out``, ``-q/--quiet``,
  ``--seed`` (the algorithm's seed) and ``--sensor-seed`` (the simulated
  camera's), ``--sim-points K`` (the simulated camera's points a frame),
  ``--prior NAME`` (a comma-separated list where a command takes several),
  ``--library FILE`` (a prior library file), ``--config FILE``,
  ``--joint-map FILE``, ``--scale-units UNIT``;
* a short flag is the same long option wherever it appears;
* every option sits in one of :data:`PANELS` and every numeric option has a
  range (Typer's ``min``/``max``), so a bad value exits 2 naming the option
  before any work;
* enumerations are ``Literal`` types (Typer lists the choices and refuses
  others); comma-separated lists are :class:`Items` (checked by a callback,
  and by ``--config``'s reader);
* defaults are shown by Typer (``show_default``); a default that is computed
  at run time (``None``) says what it becomes through ``show_default="..."``.

The vocabularies are the library's own tuples, so a new prior or solver
reaches the command line with no edit here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import typer

from ..errors import ArgumentError
from ..experiments.generalise import FACTOR_CRITERIA, SETTINGS, STUDIES
from ..experiments.sweep.spec import GROUND_TRUTHS, PROTOCOLS
from ..manifold.projection import SOLVERS
from ..priors.library.pooled import PRIOR_NAMES as LIBRARY_PRIORS
from ..priors.library.pooled import VELOCITY_SCOPES
from ..tracking.config import DYNAMICS_CHOICES, PAPER_PRIORS, PRIOR_NAMES

# --------------------------------------------------------------------------- help panels
INPUT, SENSOR, PRIOR, FILTER, OUTPUT, RUN = "Input", "Sensor", "Prior", "Filter", "Output", "Run"
#: every option's panel is one of these (Run: seeds, workers, scheduler, force, config ...)
PANELS = (INPUT, SENSOR, PRIOR, FILTER, OUTPUT, RUN)

# --------------------------------------------------------------------------- ranges
#: seeds are non-negative and unbounded above (the sweep's run seeds are 63-bit:
#: ``artrack.experiments.sweep.spec.run_seed``); the only numeric options without a maximum
UNBOUNDED = ("--seed", "--sensor-seed", "--seeds")
#: frames of a clip (a frame index or a count); far above any recording, small enough to be a typo guard
MAX_FRAMES = 10 ** 7
#: particles of a filter and points a simulated frame: far above the paper's (1500 particles, 1000 points) and
#: what a machine holds; the memory check (``artrack.tracking.resources``) refuses what does not fit below them
MAX_PARTICLES = 100_000
MAX_POINTS = 1_000_000
MAX_TRIALS = 10_000
MAX_WORKERS = 256

# --------------------------------------------------------------------------- enumerations (Typer choices)
Solver = Literal[SOLVERS]
Protocol = Literal[PROTOCOLS]
GroundTruth = Literal[GROUND_TRUTHS]
Dynamics = Literal[DYNAMICS_CHOICES]
Study = Literal[STUDIES]
Settings = Literal[SETTINGS]
FactorCriterion = Literal[FACTOR_CRITERIA]
VelocityScope = Literal[VELOCITY_SCOPES]
Subsample = Literal["random", "voxel"]  # artrack.simulation.sensor.subsample's methods

def option(default, *decls: str, help: str, panel: str, **kw) -> typer.models.OptionInfo:  # noqa: A002
    """``typer.Option`` with the help text and the panel required (the two things every option must have)."""
    if panel not in PANELS:
        raise ValueError(f"unknown help panel {panel!r}; use one of {PANELS}")
    return typer.Option(default, *decls, help=help, rich_help_panel=panel, **kw)


def argument(default, *, help: str, **kw) -> typer.models.ArgumentInfo:  # noqa: A002
    """``typer.Argument`` with its help text required (listed under Arguments, above the panels)."""
    return typer.Argument(default, help=help, **kw)


# --------------------------------------------------------------------------- comma-separated lists
@dataclass(frozen=True)
class Items:
    """The items of a comma-separated list option: their type and range or choices.

    ``extra`` are words taken besides the items (``all``). Checked on the
    command line by the option's callback and in a config file by
    :func:`artrack.cli._config.load_config`; the command reads the values
    with :meth:`parse`.
    """

    kind: type                       # int, float or str
    choices: tuple | None = None
    min: float | None = None
    max: float | None = None
    extra: tuple = ()

    def problem(self, text) -> str | None:
        """What is wrong with ``text`` (without the option's name), or None."""
        if not isinstance(text, str):
            return f"takes a comma-separated list, got {text!r}"
        words = [w for w in text.replace(" ", "").split(",") if w]
        if not words:
            return "is empty"
        if self.extra and any(w in self.extra for w in words):
            return None if len(words) == 1 else f"takes {' or '.join(self.extra)} alone, got {text!r}"
        if self.choices is not None:
            bad = [w for w in words if w not in self.choices]
            return None if not bad else (f"takes {', '.join(self.choices + self.extra)} (comma-separated), "
                                         f"got {', '.join(map(repr, bad))}")
        try:
            values = [self.kind(w) for w in words]
        except ValueError:
            what = "integers" if self.kind is int else "numbers"
            return f"takes comma-separated {what}, got {text!r}"
        for v in values:
            if not math.isfinite(v) or (self.min is not None and v < self.min) or (self.max is not None
                                                                                   and v > self.max):
                return f"takes values in [{self._bound(self.min)}, {self._bound(self.max)}], got {v!r}"
        return None

    def _bound(self, b) -> str:
        return "..." if b is None else str(int(b)) if self.kind is int else f"{b:g}"

    def parse(self, text, option: str) -> tuple:
        """The values of ``text`` (a tuple, in the given order), or an ArgumentError naming ``option``."""
        msg = self.problem(text)
        if msg is not None:
            raise ArgumentError(f"{option} {msg}")
        words = tuple(w for w in text.replace(" ", "").split(",") if w)
        return words if self.kind is str else tuple(self.kind(w) for w in words)

    def callback(self):
        """The option's Typer callback: a bad list exits 2 naming the option, before any work."""
        def check(value):
            if value is not None:
                msg = self.problem(value)
                if msg is not None:
                    raise typer.BadParameter(msg)
            return value
        return check


def list_option(default, *decls: str, items: Items, help: str, panel: str, **kw) -> typer.models.OptionInfo:  # noqa: A002
    """A comma-separated list option (a string on the command line and in config.toml) of ``items``."""
    info = option(default, *decls, help=help, panel=panel, callback=items.callback(),
                  metavar=kw.pop("metavar", "LIST"), **kw)
    info.artrack_items = items  # read by _config (the file's values) and tests/cli/test_options.py
    return info


def items_of(info) -> Items | None:
    """The :class:`Items` of a list option's ``OptionInfo`` (None for other options)."""
    return getattr(info, "artrack_items", None)


def parsed_by(parse, errors=(ValueError,)):
    """A callback that checks an option's text with ``parse`` as it is parsed (from the flags or --config), so
    that a bad value exits 2 naming the option before any work; the text itself is kept."""
    def check(value):
        if value is not None:
            try:
                parse(value)
            except errors as exc:
                raise typer.BadParameter(str(exc)) from None
        return value

    return check


def choice_option(values, default, *decls: str, help: str, panel: str, **kw) -> typer.models.OptionInfo:  # noqa: A002
    """An option of one of ``values`` (a ``str`` annotation; a ``Literal`` annotation does the same natively).

    For vocabularies built at run time: checked by a callback on every path (flags and --config), listed in
    the help as ``<a|b|c>``, and recorded (``artrack_choices``) for the config reader and the tests."""
    values = tuple(values)

    def check(value):
        if value is not None and value not in values:
            raise typer.BadParameter(f"{value!r} is not one of {', '.join(map(repr, values))}.")
        return value

    info = option(default, *decls, help=help, panel=panel, callback=check, metavar=f"<{'|'.join(values)}>", **kw)
    info.artrack_choices = values
    return info


def choices_of(info) -> tuple | None:
    """The values a :func:`choice_option` takes (None for other options)."""
    return getattr(info, "artrack_choices", None)


PARTICLE_ITEMS = Items(int, min=1, max=MAX_PARTICLES)
PRIOR_ITEMS = Items(str, choices=PRIOR_NAMES)
#: ``learn --evaluate --prior``: the priors a library holds
LIBRARY_PRIOR_ITEMS = Items(str, choices=LIBRARY_PRIORS)
#: ``samples --prior``: the paper's three priors (Fig. 2), or ``all`` for the three panels
SAMPLE_PRIOR_ITEMS = Items(str, choices=PAPER_PRIORS, extra=("all",))
SEED_ITEMS = Items(int, min=0)
STD_FACTOR_ITEMS = Items(float, min=1e-3, max=100.0)


# --------------------------------------------------------------------------- the shared options
def particles_option(default: int, help: str = "Particles of the filter."):  # noqa: A002
    return option(default, "--particles", "-n", min=1, max=MAX_PARTICLES, help=help, panel=FILTER)


def particle_list_option(default: str, help: str = "Particles of the filter, comma-separated (one run a count)."):  # noqa: A002
    return list_option(default, "--particles", "-n", items=PARTICLE_ITEMS, help=help, panel=FILTER,
                       metavar="N,...")


def frames_option(default: int | None = None, help: str = "Frames from the start of each clip.",  # noqa: A002
                  *, min: int = 2, show_default: bool | str = "whole clips"):  # noqa: A002
    """``-t/--frames``: at least 2 for tracking (one frame given, one tracked)."""
    return option(default, "--frames", "-t", min=min, max=MAX_FRAMES, help=help, panel=INPUT,
                  show_default=show_default if default is None else True)


def out_option(default, help: str):  # noqa: A002
    return option(default, "--out", "-o", help=help, panel=OUTPUT)


def quiet_option(help: str = "No progress output and no summary."):  # noqa: A002
    return option(False, "--quiet", "-q", help=help, panel=OUTPUT)


def seed_option(help: str, default: int = 0):  # noqa: A002
    return option(default, "--seed", min=0, help=help, panel=RUN)


def sensor_seed_option(help: str = "Seed of the simulated camera's noise and point sampling."):  # noqa: A002
    return option(0, "--sensor-seed", min=0, help=help, panel=SENSOR)


def sim_points_option(default: int = 1000, help: str = "Points a frame of the simulated camera (K)."):  # noqa: A002
    return option(default, "--sim-points", min=1, max=MAX_POINTS, help=help, panel=SENSOR, metavar="K")


def prior_list_option(default: str, help: str, items: Items = PRIOR_ITEMS):  # noqa: A002
    """``--prior NAME,...``: the priors' names, comma-separated (``items``: the names a command takes)."""
    return list_option(default, "--prior", items=items, help=help, panel=PRIOR, metavar="NAME,...")


def trials_option(default: int):
    return option(default, "--trials", min=1, max=MAX_TRIALS, help="Trials per clip, prior and particle count.",
                  panel=RUN)


def workers_option():
    return option(None, "--workers", min=1, max=MAX_WORKERS, help="Workers of the embedded Dask LocalCluster "
                  "(not with --scheduler).", show_default="one a core", panel=RUN)


def scheduler_option():
    return option(None, "--scheduler", help="Address of a running Dask scheduler (tcp://HOST:PORT) to run on "
                  "instead of an embedded LocalCluster.", panel=RUN)


def ground_truth_option():
    return option("recorded", "--ground-truth", help="What the runs are scored against: recorded (the motion "
                  "capture) or pf (the paper's pseudo-ground-truth: a projected-prior filter of "
                  "--gt-particles).", panel=INPUT)


def gt_particles_option():
    return option(10000, "--gt-particles", min=1, max=MAX_PARTICLES, help="Particles of the pseudo-ground-truth "
                  "filter (--ground-truth pf).", panel=INPUT)


def train_option(help: str, **kw):  # noqa: A002
    return option(None, "--train", help=help, panel=PRIOR, metavar="BVH", **kw)


def std_factors_option():
    return list_option(None, "--std-factors", items=STD_FACTOR_ITEMS, metavar="F,...", panel=PRIOR,
                       help="Sensitivity: also run every prior with every std × each factor, e.g. 0.5,1,1.5,2,3 "
                            "(at the smallest and largest particle count).")


def joint_map_option():
    """``--joint-map FILE.toml``: the model points' joints, for BVH names the aliases do not know."""
    return option(None, "--joint-map", panel=INPUT, metavar="FILE",
                  help="TOML file naming the BVH joint of tracking-model points the aliases do not recognise, "
                       "e.g. l_shoulder = \"LeftArm\" (see `artrack inspect`).")


def scale_units_option():
    """``--scale-units``: metres per BVH file unit, for files whose unit cannot be told."""
    return option(None, "--scale-units", panel=INPUT, metavar="UNIT", show_default="detected from the body",
                  help="The BVH file's length unit: m, cm, mm, inch, cmu or metres per file unit.")


def force_option():
    return option(False, "--force", help="Run even when the memory estimate exceeds what the machine has.",
                  panel=RUN)


def given(ctx, name: str) -> bool:
    """Whether the option ``name`` (its Python name) was given: on the command line, in --config or the environment."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name in ("COMMANDLINE", "DEFAULT_MAP", "ENVIRONMENT", "PROMPT")
