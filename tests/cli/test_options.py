"""The command line's conventions (issue 30), checked on every parameter of every command.

Walks the Typer app (``typer.main.get_command(app)``: a click group whose
commands carry ``.params``), so a command or option added later is checked
with no edit here:

* every parameter has help text, every option a help panel of
  :data:`artrack.cli._options.PANELS`, and no help text repeats a default
  Typer shows (only a computed, ``None`` default may be described);
* a long option name has one type across all commands (a comma-separated
  list counts as its items' type, and a command may take a subset of the
  names another takes: ``learn --prior`` the library priors);
* the shared short flags (-n, -t, -o, -q) are the same long options wherever
  they appear, and a short flag never means two options;
* every numeric option has a range, and a value outside it, or a word for a
  number, or a name outside an option's choices, exits 2 with the option's
  name, reported by the parser before the command runs (nothing is written);
* a ``--config`` file's values are checked the same way, naming the file and
  the key, and an earlier version's key names its new one.

No tracking runs here: every case ends in an argument error.
"""

from __future__ import annotations

import enum
import typing

import pytest
import typer
from typer.testing import CliRunner

from artrack.cli._config import RENAMED
from artrack.cli._options import PANELS, UNBOUNDED, choices_of, items_of
from artrack.cli.app import app

runner = CliRunner()
COMMANDS = dict(sorted(typer.main.get_command(app).commands.items()))
#: the shared short flags and their long options
SHORT = {"-n": "--particles", "-t": "--frames", "-o": "--out", "-q": "--quiet"}


def _params():
    return [(name, p) for name, cmd in COMMANDS.items() for p in cmd.params]


def _options():
    return [(name, p) for name, p in _params() if p.param_type_name == "option"]


def _long(p) -> str:
    return next(o for o in p.opts if o.startswith("--"))


def _id(case) -> str:
    return f"{case[0]} {_long(case[1]) if case[1].param_type_name == 'option' else case[1].name}"


def _kind(p) -> tuple:
    """``(type name, choices or None)`` of an option: a list's items, a Literal's or an Enum's values."""
    info = p.type_descriptor.parameter_info
    items = items_of(info)
    if items is not None:
        return items.kind.__name__, None if items.choices is None else frozenset(items.choices)
    if choices_of(info) is not None:
        return "str", frozenset(choices_of(info))
    ann = p.type_descriptor.annotation
    if typing.get_origin(ann) in (list, tuple):
        ann = typing.get_args(ann)[0]
    if typing.get_origin(ann) is typing.Literal:
        return "str", frozenset(typing.get_args(ann))
    if isinstance(ann, type) and issubclass(ann, enum.Enum):
        return "str", frozenset(m.value for m in ann)
    return getattr(ann, "__name__", str(ann)), None


def _is_numeric(p) -> bool:
    return p.param_type_name == "option" and _kind(p)[0] in ("int", "float") and not p.is_flag


def _range(p) -> tuple:
    """``(min, max)`` of a numeric option (a list option's items')."""
    items = items_of(p.type_descriptor.parameter_info)
    return (items.min, items.max) if items is not None else (p.min, p.max)


def _required(p, tmp_path) -> list:
    """A placeholder for a required parameter: nothing of it exists, and it is never read."""
    if p.param_type_name == "argument":
        return [str(tmp_path / "missing.bvh")]
    return [_long(p), str(tmp_path / "out")]


def _invoke(command: str, tmp_path, *args, skip=None):
    """``artrack COMMAND ARGS`` with every other required parameter given a placeholder."""
    base = [command]
    for p in COMMANDS[command].params:
        if p.required and p is not skip:
            base += _required(p, tmp_path)
    return runner.invoke(app, [*base, *args])


def _refused_by_the_parser(res, name: str, tmp_path, keep=()) -> None:
    out = res.output
    assert res.exit_code == 2, out
    assert name in out, out
    assert "Traceback" not in out
    assert "--help' for help" in out, out           # a usage error: the command never ran
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep), out  # nothing written


NUMERIC = [c for c in _options() if _is_numeric(c[1])]
CHOICES = [c for c in _options() if _kind(c[1])[1] is not None]


def test_the_app_has_the_commands_and_each_prints_its_help():
    for name in ("track", "demo", "sweep", "study", "learn", "samples", "simulate", "show-frame", "render",
                 "view", "covariance", "inspect", "bench"):
        assert name in COMMANDS
        res = runner.invoke(app, [name, "--help"])
        assert res.exit_code == 0, res.output


@pytest.mark.parametrize("case", _params(), ids=_id)
def test_every_parameter_has_help_text(case):
    _, p = case
    assert (p.help or "").strip(), f"{_id(case)} has no help text"


@pytest.mark.parametrize("case", _options(), ids=_id)
def test_every_option_is_in_a_help_panel(case):
    _, p = case
    assert p.rich_help_panel in PANELS, f"{_id(case)}: panel {p.rich_help_panel!r} is not one of {PANELS}"


@pytest.mark.parametrize("case", _options(), ids=_id)
def test_a_shown_default_is_not_written_again_in_the_help(case):
    _, p = case
    if "default:" in (p.help or "").lower() or "(default" in (p.help or "").lower():
        assert p.default is None, f"{_id(case)} writes its default {p.default!r}, which Typer shows already"


def test_a_long_option_has_one_type_in_every_command():
    by_name: dict = {}
    for command, p in _options():
        by_name.setdefault(_long(p), []).append((command, _kind(p)))
    for name, uses in by_name.items():
        kinds = {k[0] for _, k in uses}
        assert len(kinds) == 1, f"{name} has several types: {uses}"
        choices = [k[1] for _, k in uses]
        if any(c is not None for c in choices):
            assert all(c is not None for c in choices), f"{name}: some commands check its names, some do not: {uses}"
            widest = max(choices, key=len)
            for command, (_, c) in uses:
                assert c <= widest, f"{name}: {command} takes names the others do not: {sorted(c - widest)}"


def test_short_flags_are_the_same_long_options_everywhere():
    seen: dict = {}
    for command, p in _options():
        shorts = [o for o in (*p.opts, *p.secondary_opts) if not o.startswith("--")]
        for s in shorts:
            seen.setdefault(s, set()).add(_long(p))
            if s in SHORT:
                assert _long(p) == SHORT[s], f"{command}: {s} is {_long(p)}, not {SHORT[s]}"
        if _long(p) in SHORT.values():
            want = next(s for s, long in SHORT.items() if long == _long(p))
            assert want in shorts, f"{command} {_long(p)} lacks its short flag {want}"
    for s, longs in seen.items():
        assert len(longs) == 1, f"{s} means {sorted(longs)}"


@pytest.mark.parametrize("case", NUMERIC, ids=_id)
def test_every_numeric_option_has_a_range(case):
    _, p = case
    lo, hi = _range(p)
    assert lo is not None, f"{_id(case)} has no minimum"
    assert hi is not None or _long(p) in UNBOUNDED, f"{_id(case)} has no maximum"


def test_the_shared_numbers_have_the_shared_ranges():
    for command, p in NUMERIC:
        lo, _ = _range(p)
        if _long(p) in ("--seed", "--sensor-seed", "--seeds"):
            assert lo == 0, f"{command} {_long(p)}: seeds start at 0"
        if _long(p) in ("--particles", "--sim-points", "--gt-particles", "--trials", "--workers"):
            assert lo == 1, f"{command} {_long(p)}: a count starts at 1"


def test_a_shared_count_has_one_range_everywhere():
    ranges: dict = {}
    for command, p in NUMERIC:
        if _long(p) in ("--particles", "--sim-points", "--seed", "--sensor-seed", "--trials", "--workers"):
            ranges.setdefault(_long(p), {}).setdefault(_range(p), []).append(command)
    for name, by_range in ranges.items():
        assert len(by_range) == 1, f"{name} has several ranges: {by_range}"


def _below(p) -> str:
    lo, hi = _range(p)
    bad = lo - 1 if lo is not None else hi + 1
    return str(int(bad)) if _kind(p)[0] == "int" else repr(float(bad))


@pytest.mark.parametrize("case", NUMERIC, ids=_id)
def test_a_number_out_of_range_exits_2_naming_the_option(case, tmp_path):
    command, p = case
    if _range(p) == (None, None):
        pytest.skip("no range (test_every_numeric_option_has_a_range fails)")
    res = _invoke(command, tmp_path, _long(p), _below(p), skip=p)
    _refused_by_the_parser(res, _long(p), tmp_path)
    lo, hi = _range(p)
    if lo is not None and hi is not None:
        above = str(int(hi) + 1) if _kind(p)[0] == "int" else repr(float(hi) * 2 + 1)
        _refused_by_the_parser(_invoke(command, tmp_path, _long(p), above, skip=p), _long(p), tmp_path)


@pytest.mark.parametrize("case", NUMERIC, ids=_id)
def test_a_word_for_a_number_exits_2_naming_the_option(case, tmp_path):
    command, p = case
    res = _invoke(command, tmp_path, _long(p), "many", skip=p)
    _refused_by_the_parser(res, _long(p), tmp_path)


@pytest.mark.parametrize("case", CHOICES, ids=_id)
def test_a_name_outside_the_choices_exits_2_naming_the_option(case, tmp_path):
    command, p = case
    res = _invoke(command, tmp_path, _long(p), "no-such-name", skip=p)
    _refused_by_the_parser(res, _long(p), tmp_path)


@pytest.mark.parametrize("args, name", [
    (["sweep", "default", "-n", "10,x"], "--particles"),
    (["sweep", "default", "-n", "10,0"], "--particles"),
    (["sweep", "default", "--prior", "angular,gaussian"], "--prior"),
    (["sweep", "default", "--prior", ","], "--prior"),
    (["sweep", "default", "--std-factors", "0.5,-1"], "--std-factors"),
    (["sweep", "default", "--occlusion", "0.7:0.3"], "--occlusion"),
    (["study", "a.bvh", "b.bvh", "--conditions", "baseline,foggy"], "--conditions"),
    (["learn", "a.bvh", "--evaluate", "loo", "--prior", "brownian"], "--prior"),
    (["learn", "a.bvh", "--evaluate", "loo", "--seeds", "0,-1"], "--seeds"),
    (["samples", "--prior", "all,angular"], "--prior"),
])
def test_a_bad_list_exits_2_naming_the_option(args, name, tmp_path):
    res = runner.invoke(app, [*args, "-o", str(tmp_path / "out")])
    _refused_by_the_parser(res, name, tmp_path)


def _config_commands():
    return [name for name, cmd in COMMANDS.items() if any(p.name == "config" for p in cmd.params)]


def _key(p) -> str:
    return _long(p)[2:].split("/")[0]


CONFIG_NUMERIC = [c for c in NUMERIC if c[0] in _config_commands() and _range(c[1]) != (None, None)]


@pytest.mark.parametrize("case", CONFIG_NUMERIC, ids=_id)
def test_a_config_file_value_out_of_range_exits_2_naming_file_and_key(case, tmp_path):
    command, p = case
    conf = tmp_path / "run.toml"
    bad = _below(p)
    conf.write_text(f'{_key(p)} = {bad if items_of(p.type_descriptor.parameter_info) is None else repr(bad)}\n')
    res = _invoke(command, tmp_path, "--config", str(conf))
    out = res.output
    assert res.exit_code == 2, out
    assert str(conf) in out and f"key '{_key(p)}'" in out, out
    assert sorted(x.name for x in tmp_path.iterdir()) == ["run.toml"], out


@pytest.mark.parametrize("command, old, new", [(c, old, new) for c, keys in RENAMED.items()
                                               for old, (new, _) in keys.items()])
def test_an_old_config_key_names_the_new_one(command, old, new, tmp_path):
    params = {_key(p) for p in COMMANDS[command].params if p.param_type_name == "option"}
    if new not in params:
        pytest.skip(f"artrack {command} has no --{new} yet")
    conf = tmp_path / "old.toml"
    conf.write_text(f"{old} = {1000 if old == 'points' else repr('angular')}\n")
    res = _invoke(command, tmp_path, "--config", str(conf))
    assert res.exit_code == 2, res.output
    assert f"key '{old}'" in res.output and f"'{new}'" in res.output, res.output
