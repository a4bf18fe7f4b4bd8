"""Config files for the commands: ``--config FILE.toml`` gives every option, and each run writes its own.

A config file is a flat TOML table whose keys are a command's options and
arguments, spelt as on the command line without the dashes (``sensor-seed``)
or as Python names (``sensor_seed``)::

    # run.toml, for `artrack track --config run.toml`
    bvh = "/data/wave.bvh"
    prior = "angular"
    particles = 250
    scale = ["l_ankle=0.1", "r_ankle=0.1"]

The mechanism is generic: :func:`config_option` is one eager ``--config``
option that a command adds to its signature; its callback reads the file,
checks every key against the command's own parameters (read from the
command function's signature) (so options added to a
command later are picked up with no edit here) and hands the values to click
as the context's ``default_map``. Flags given on the command line therefore
override the file, and the file overrides the built-in defaults. Values are
checked against the parameter's annotation, bounds and choices in the
command's signature (an integer option takes a TOML integer, a ``min=1``
option a value of at least 1, a ``Literal`` one of its names, a
comma-separated list option its :class:`~artrack.cli._options.Items`) and a
wrong one is a :class:`~artrack.errors.ConfigError` naming the file and the
key; so is a key of an earlier version (:data:`RENAMED`: ``priors``,
``points`` as K, ...), which names the new one. Relative paths in a file are
read like relative paths on the command line: from the current directory.

:func:`resolved_config` is the other direction: every parameter of the
running command with its final value (paths made absolute, options left at
``None`` omitted: TOML has no null, and an absent key means the same default),
and :func:`dumps_toml` writes it. ``artrack track --config RUN/config.toml
--out NEW`` then repeats a run with the same settings (tomllib only reads, so
the small writer here covers what a flat table of options needs: strings,
integers, floats, booleans and lists of them).
"""

from __future__ import annotations

import enum
import inspect
import json
import math
import os
import types
import typing
from dataclasses import dataclass
from pathlib import Path

import typer

from ..errors import ConfigError
from ._options import RUN, choices_of, items_of

try:  # Typer >= 0.2x carries its own fork of click
    from typer._click.globals import get_current_context
except ImportError:  # pragma: no cover - older Typer on click
    from click import get_current_context

__all__ = ["config_option", "load_config", "resolved_config", "dumps_toml", "write_toml", "config_extras",
           "write_resolved_config"]

#: the parameters that never come from (nor go into) a config file
_SKIP = {"config", "help"}


@dataclass(frozen=True)
class _Param:
    """What a config file needs to know of one parameter of a command (read from its signature)."""

    name: str        # the Python name (click's ``ctx.params`` key)
    key: str         # the long flag without dashes, or the argument's name
    kind: type       # bool, int, float, str, Path or an Enum
    multi: bool      # a list option (``--scale`` repeated) or a variadic argument
    min: float | None
    max: float | None
    choices: tuple | None = None
    items: object = None  # a comma-separated list option's :class:`~artrack.cli._options.Items`


def _base(annotation):
    """``(type, is_list)`` of an annotation, without ``| None``."""
    multi = False
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        annotation = args[0] if len(args) == 1 else str
    if typing.get_origin(annotation) in (list, tuple, typing.List, typing.Tuple):  # noqa: UP006
        multi = True
        args = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        annotation = args[0] if args else str
    if typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation, multi


def _choices(kind) -> tuple | None:
    """The values an ``Enum`` or ``Literal`` annotation allows (None for any other type)."""
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return tuple(m.value for m in kind)
    if typing.get_origin(kind) is typing.Literal:
        return typing.get_args(kind)
    return None


def command_params(command) -> dict:
    """``{name: _Param}`` for every parameter of a Typer command, from the function behind it.

    Read from the signature (annotations and ``typer.Option``/``typer.Argument``
    defaults) rather than from click's parameter objects, which differ between
    Typer versions; an option added to the command later is found the same way.
    """
    func = inspect.unwrap(command.callback)
    hints = typing.get_type_hints(func, include_extras=False)
    out = {}
    for name, p in inspect.signature(func).parameters.items():
        info = p.default
        ann = hints.get(name, str)
        if name in _SKIP or not isinstance(info, typer.models.ParameterInfo):
            continue
        if isinstance(ann, type) and issubclass(ann, typer.Context):
            continue
        kind, multi = _base(ann)
        longs = [d for d in (getattr(info, "param_decls", None) or ()) if d.startswith("--")]
        key = longs[0][2:].split("/")[0] if isinstance(info, typer.models.OptionInfo) and longs else name
        choices = _choices(kind) or choices_of(info)
        out[name] = _Param(name, key, kind if kind in (bool, int, float, Path) else str, multi, info.min, info.max,
                           choices, items_of(info))
    return out


_WANTS = {bool: "true or false", int: "an integer", float: "a number", str: "a string", Path: "a path (string)"}


def _check_scalar(value, p: _Param, where: str):
    """``value`` as the command line would give it, or a ConfigError naming ``where`` (file and key)."""
    kind = p.kind
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    ok = {bool: isinstance(value, bool),
          int: isinstance(value, int) and not isinstance(value, bool),
          float: number,
          # a plain string option also takes a number, as the command line does (--scale-units 0.01)
          str: isinstance(value, str) or number,
          Path: isinstance(value, str)}.get(kind, isinstance(value, str))
    if not ok:
        raise ConfigError(f"{where} must be {_WANTS.get(kind, 'a string')}, got {value!r} ({type(value).__name__})")
    if kind is str and not isinstance(value, str):
        value = str(value)
    if kind is float and not math.isfinite(value) and (p.min is not None or p.max is not None):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    if p.min is not None and value < p.min:
        raise ConfigError(f"{where} must be at least {p.min}, got {value!r}")
    if p.max is not None and value > p.max:
        raise ConfigError(f"{where} must be at most {p.max}, got {value!r}")
    if p.choices is not None and value not in p.choices:
        raise ConfigError(f"{where} must be one of {', '.join(map(str, p.choices))}, got {value!r}")
    if p.items is not None and p.items.problem(value) is not None:
        raise ConfigError(f"{where} {p.items.problem(value)}")
    return value


#: keys of earlier versions' config files, by command: ``{old key: (new key, test)}``; the old key is refused
#: with the new one named when the command has the new key and the value passes ``test`` (None: any value).
#: ``track --points`` was K (an integer) or a path and is now a path only.
RENAMED = {
    "sweep": {"priors": ("prior", None), "points": ("sim-points", None),
              "depth-noise": ("depth-noise-factor", None)},
    "study": {"priors": ("prior", None), "regimes": ("conditions", None)},
    "track": {"priors": ("library", None),
              "points": ("sim-points", lambda v: isinstance(v, int) or (isinstance(v, str) and v.isdigit()
                                                                         and not os.path.exists(v)))},
}


def _renamed(path, command, key, value, params) -> None:
    """Refuse an old key (see :data:`RENAMED`) with a message naming the new one."""
    old = RENAMED.get(command.name or "", {}).get(key.replace("_", "-"))
    if old is None:
        return
    new, test = old
    if any(p.key == new for p in params.values()) and (test is None or test(value)):
        raise ConfigError(f"{path}: key {key!r} is an option of earlier versions; it is now {new!r} "
                          f"(artrack {command.name} --{new})")


def load_config(path, command) -> dict:
    """The file's values for ``command``'s parameters, ``{parameter name: value}``, checked.

    Raises :class:`~artrack.errors.ConfigError` for an unreadable or malformed
    file, an unknown key (naming the keys the command takes), a key given
    twice under its two spellings, and a value of the wrong type or range.
    """
    from ..io._reading import parse_toml, read_input_text

    path = Path(path)
    try:  # a regular file only, never blocking, at most CONFIG_MAX_BYTES, nested at most MAX_NESTING deep
        text = read_input_text(path, "config", error=ConfigError)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file ({exc.strerror or exc})") from None
    data = parse_toml(text, path, ConfigError, message="not a valid TOML file")
    params = command_params(command)
    known = {**{p.key: p for p in params.values()}, **params}
    name = f"artrack {command.name}" if command.name else "the command"
    out: dict = {}
    for key, value in data.items():
        where = f"{path}: key {key!r}"
        _renamed(path, command, key, value, params)
        if key not in known:
            takes = ", ".join(p.key for p in params.values())
            raise ConfigError(f"{path}: unknown key {key!r} ({name} takes: {takes})")
        p = known[key]
        if p.name in out:
            raise ConfigError(f"{where}: {p.key!r} is given twice (as {p.key!r} and {p.name!r})")
        if isinstance(value, dict):
            raise ConfigError(f"{where}: a config file is a flat table of options, not a [table]")
        if p.multi:
            items = value if isinstance(value, list) else [value]
            out[p.name] = [_check_scalar(v, p, f"{where} item {i}") for i, v in enumerate(items)]
        elif isinstance(value, list):
            raise ConfigError(f"{where} takes one value, got a list {value!r}")
        else:
            out[p.name] = _check_scalar(value, p, where)
    return out


def _load(ctx: typer.Context, param: typer.CallbackParam, value):
    """The eager callback of ``--config``: the file's values become the defaults of the other options."""
    if value is None:
        return value
    from ._common import user_errors

    with user_errors():
        values = load_config(value, ctx.command)
    ctx.default_map = {**(ctx.default_map or {}), **values}
    return value


def config_option():
    """The ``--config FILE.toml`` option; a command adds ``config: Path | None = config_option()``."""
    return typer.Option(None, "--config", callback=_load, is_eager=True, dir_okay=False, metavar="FILE",
                        rich_help_panel=RUN,
                        help="Read every option from this TOML file (keys as the long options without dashes; "
                             "flags given here override it). Each run writes its own as config.toml.")


# --------------------------------------------------------------------------- writing
def _absolute(value, p: _Param):
    # a Path option, or a plain string that names an existing file (the BVH list of
    # `sweep`, `track --points FILE`): absolute, so the config repeats the run from anywhere
    if isinstance(value, os.PathLike) or p.kind is Path:
        return os.path.abspath(os.fspath(value))
    if isinstance(value, str) and value and os.path.exists(value):
        return os.path.abspath(value)
    return value


def resolved_config(ctx=None) -> dict:
    """Every parameter of the running command with its final value, ``{config key: value}``, in order.

    Options left at ``None`` are omitted; paths are absolute; tuples are lists.
    """
    ctx = ctx or get_current_context()
    out = {}
    for p in command_params(ctx.command).values():
        v = ctx.params.get(p.name)
        if v is None:
            continue
        if isinstance(v, enum.Enum):
            v = v.value
        if isinstance(v, (list, tuple)):
            v = [_absolute(x, p) for x in v]
        else:
            v = _absolute(v, p)
        out[p.key] = v
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)  # the shortest text that reads back to the same double
        return r if any(c in r for c in ".en") else r + ".0"
    if isinstance(v, str):
        # JSON's escapes are TOML basic-string escapes. A path's bytes that are not UTF-8 (surrogates) have no
        # TOML form: they are written as U+FFFD, so the config is still written and names the path it can
        v = v.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, os.PathLike):
        return _toml_value(os.fspath(v))
    raise TypeError(f"cannot write a {type(v).__name__} to a TOML config: {v!r}")


def dumps_toml(mapping: dict, header: str = "") -> str:
    """A flat TOML table of str/int/float/bool/list values (``None`` values are left out)."""
    lines = [f"# {h}" for h in header.splitlines()]
    for k, v in mapping.items():
        if v is None:
            continue
        key = k if k and all(c.isalnum() or c in "-_" for c in k) else json.dumps(k)
        lines.append(f"{key} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def write_toml(path, mapping: dict, header: str = "") -> None:
    Path(path).write_text(dumps_toml(mapping, header), encoding="utf-8")


def _header(ctx) -> str:
    return (f"artrack {ctx.command.name}: every option, resolved (paths absolute). Repeat it with\n"
            f"  artrack {ctx.command.name} --config THIS_FILE --out NEW_FOLDER")


def config_extras(ctx=None) -> dict:
    """``{"config.toml": write(path)}`` for :func:`artrack.io.rundir.save_run`'s ``extras``."""
    ctx = ctx or get_current_context()
    cfg, header = resolved_config(ctx), _header(ctx)
    return {"config.toml": lambda path: write_toml(path, cfg, header)}


def write_resolved_config(folder, ctx=None) -> Path:
    """Write the running command's resolved options to ``folder/config.toml`` (atomically)."""
    from ..io._files import write_text_atomic

    ctx = ctx or get_current_context()
    path = Path(folder) / "config.toml"
    write_text_atomic(path, dumps_toml(resolved_config(ctx), _header(ctx)))
    return path
