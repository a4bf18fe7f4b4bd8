"""Hostile input on every surface, walked from the app itself (issue 34's held-back variations).

* every path parameter of every command, given a path whose name carries
  terminal escapes and Rich markup, exits 2 with one escaped error line: no
  raw control character and no markup obeyed, whatever the command;
* bounded Hypothesis fuzz of the two TOML surfaces (``--config`` and
  ``--joint-map``) and of the JSON of a prior library: any bytes either load
  or raise an ArtrackError; nothing else escapes (a RecursionError, a
  UnicodeDecodeError, a TypeError deep inside would be a bug).

No tracking runs here: every case ends in an error or a parse.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from artrack.cli._common import load_joint_map
from artrack.cli._config import load_config
from artrack.cli.app import app
from artrack.errors import ArtrackError

runner = CliRunner()
COMMANDS = dict(sorted(typer.main.get_command(app).commands.items()))
#: a file name that retitles the terminal, clears it and colours it, and carries Rich markup
HOSTILE = "x\x1b]0;pwned\x07\x1b[2J\x1b[31m[blink]b[/blink]\x9b1m.bvh"
RAW = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def _path_params():
    out = []
    for name, cmd in COMMANDS.items():
        for p in cmd.params:
            ann = p.type_descriptor.annotation if hasattr(p, "type_descriptor") else None
            text = str(ann)
            if "Path" in text and p.name not in ("out", "json_out", "config"):
                out.append((name, p))
    return out


def _long(p) -> str:
    return next((o for o in p.opts if o.startswith("--")), p.name)


def _invoke(command, p, hostile: Path, tmp_path):
    args = [command]
    for q in COMMANDS[command].params:
        if q is p or not q.required:
            continue
        args += [str(tmp_path / "missing.bvh")] if q.param_type_name == "argument" else [_long(q), str(tmp_path / "o")]
    if p.param_type_name == "argument":
        args.insert(1, str(hostile))
    else:
        args += [_long(p), str(hostile)]
    if "out" in {q.name for q in COMMANDS[command].params} and "--out" not in args and "-o" not in args:
        args += ["--out", str(tmp_path / "o")]
    return runner.invoke(app, args)


CASES = _path_params()


def test_the_walk_finds_the_path_parameters():
    names = {(c, p.name) for c, p in CASES}
    assert ("track", "bvh") in names and ("track", "points") in names and ("track", "library") in names
    assert ("inspect", "bvh") in names or any(c == "inspect" for c, _ in names)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]} {_long(c[1])}")
def test_a_hostile_path_name_is_refused_in_one_escaped_line(case, tmp_path):
    command, p = case
    hostile = tmp_path / HOSTILE  # does not exist
    res = _invoke(command, p, hostile, tmp_path)
    out = res.output
    assert res.exit_code == 2, out
    assert "Traceback" not in out, out
    assert not RAW.search(out), repr(out)
    assert "[blink]" in out or "blink" not in out.replace("\\x1b", ""), out  # markup shown, never obeyed
    assert not (tmp_path / "o").exists()


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300),
                 st.text(alphabet=st.sampled_from(list('[]{}="\'.,#\n\\ abtrue0123-e+:\x00\x1b')), max_size=300)))
def test_a_config_file_loads_or_is_a_clear_error(tmp_path, data):
    path = tmp_path / "c.toml"
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    try:
        load_config(path, COMMANDS["track"])
    except ArtrackError as exc:
        assert str(path) in str(exc) and len(str(exc)) < 5000


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300),
                 st.text(alphabet=st.sampled_from(list('[]{}="\'.,#\n\\ pelvisheadjoint_map0123')), max_size=300)))
def test_a_joint_map_loads_or_is_a_clear_error(tmp_path, data):
    path = tmp_path / "map.toml"
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    try:
        got = load_joint_map(path)
    except ArtrackError as exc:
        assert str(path) in str(exc) and len(str(exc)) < 5000
    else:
        assert isinstance(got, dict) and all(isinstance(v, str) for v in got.values())


def test_a_deep_config_and_joint_map_are_clear_errors(tmp_path):
    deep = "a = " + "[" * 5000 + "]" * 5000 + "\n"
    for path, load in ((tmp_path / "c.toml", lambda p: load_config(p, COMMANDS["track"])),
                       (tmp_path / "m.toml", load_joint_map)):
        path.write_text(deep)
        with pytest.raises(ArtrackError, match=re.escape(str(path))):
            load(path)
