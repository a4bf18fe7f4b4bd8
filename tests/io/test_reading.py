"""artrack.io._reading: regular files only, never blocking, capped, not too deep, UTF-8 named."""

import os
import subprocess
import sys

import pytest

from artrack.errors import ArtrackError, BVHError, ConfigError, LibraryError
from artrack.io import _reading
from artrack.io._reading import (HugeInt, check_nesting, check_regular_file, parse_json, parse_toml,
                                 read_input_bytes, read_input_text, shorten)


def test_a_regular_file_is_read_whole(tmp_path):
    p = tmp_path / "a.toml"
    p.write_bytes(b"a = 1\n")
    assert read_input_bytes(p, "config") == b"a = 1\n"
    assert read_input_text(p, "config") == "a = 1\n"
    assert check_regular_file(p, "config").st_size == 6


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    code = ("import sys\nfrom artrack.io._reading import read_input_bytes\n"
            "try:\n    read_input_bytes(sys.argv[1], 'config')\nexcept ValueError as e:\n    print(e)\n")
    r = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == (f"{fifo}: is a named pipe (FIFO), not a regular file; a config file must be a "
                                "regular file")


def test_dev_zero_is_not_a_regular_file():
    with pytest.raises(ConfigError) as info:
        read_input_bytes("/dev/zero", "joint map", error=ConfigError)
    assert str(info.value) == ("/dev/zero: is a character device, not a regular file; a joint map must be a "
                               "regular file")


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(LibraryError, match=r"is a folder, not a regular file; a prior library must be"):
        read_input_bytes(tmp_path, "library", error=LibraryError)


def test_a_bvh_error_names_the_file(tmp_path):
    with pytest.raises(BVHError) as info:
        read_input_bytes("/dev/zero", "bvh", error=BVHError)
    assert info.value.path == "/dev/zero" and "a BVH clip must be a regular file" in str(info.value)


def test_a_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_input_bytes(tmp_path / "none.toml", "config")


def test_an_oversized_file_is_refused(tmp_path):
    p = tmp_path / "big.json"
    p.write_bytes(b"x" * 2000)
    with pytest.raises(ArtrackError) as info:
        read_input_bytes(p, "rows", limit=1000)
    assert str(info.value) == (f"{p}: 2000 bytes is more than the 1000 bytes a study rows file may have; is it "
                               "the right file?")
    assert len(read_input_bytes(p, "rows", limit=2000)) == 2000


def test_the_caps_are_named_in_the_message(tmp_path, monkeypatch):
    monkeypatch.setitem(_reading.KINDS, "config", ("config file", _reading.JOINT_MAP_MAX_BYTES))
    p = tmp_path / "c.toml"
    with open(p, "wb") as fh:
        fh.truncate(_reading.JOINT_MAP_MAX_BYTES + 1)
    with pytest.raises(ArtrackError) as info:
        read_input_bytes(p, "config")
    assert str(info.value) == (f"{p}: 1048577 bytes is more than the 1.0 MiB (1048576 bytes, "
                               "artrack.io._reading.CONFIG_MAX_BYTES) a config file may have; is it the right file?")
    assert _reading.CONFIG_MAX_BYTES == 1024 ** 2 and _reading.BVH_MAX_BYTES == 1024 ** 3


def test_a_file_larger_than_its_stat_says_is_refused(tmp_path, monkeypatch):
    # a /proc-like file (or one that grew after the stat) reports size 0: at most cap + 1 bytes are read
    p = tmp_path / "g.json"
    p.write_bytes(b"[" * 50)
    real = _reading.check_regular_file

    class Zero:
        def __init__(self, st):
            self.st_mode, self.st_size = st.st_mode, 0

    monkeypatch.setattr(_reading, "check_regular_file", lambda *a: Zero(real(*a)))
    with pytest.raises(ArtrackError) as info:
        read_input_bytes(p, "rows", limit=10)
    assert str(info.value) == (f"{p}: holds more than the 10 bytes a study rows file may have; is it the right "
                               "file?")


def test_invalid_utf8_names_the_file(tmp_path):
    p = tmp_path / "map.toml"
    p.write_bytes(b"pelvis = \"Hips\"\nhead = \"\xff\"\n")
    with pytest.raises(ConfigError) as info:
        read_input_text(p, "joint map", error=ConfigError)
    assert str(info.value) == f"{p}: not UTF-8 text (byte 0xff on line 2, offset 24); a joint map is UTF-8 text"


@pytest.mark.parametrize("syntax, text", [
    ("json", "[" * 5000 + "]" * 5000),
    ("json", '{"a": ' * 5000 + "1" + "}" * 5000),
    ("toml", "a = " + "[" * 5000 + "]" * 5000),
    ("toml", "a = " + "{b = " * 5000 + "1" + "}" * 5000),
])
def test_nesting_5000_deep_is_refused(syntax, text):
    with pytest.raises(ArtrackError) as info:
        check_nesting(text, "deep.x", syntax=syntax)
    assert str(info.value) == (f"deep.x: nested more than 64 deep (line 1); no {syntax.upper()} file artrack "
                               "reads nests so deep")
    parse = parse_json if syntax == "json" else parse_toml
    with pytest.raises(ArtrackError, match="nested more than 64 deep"):
        parse(text, "deep.x")


def test_brackets_in_strings_and_comments_do_not_count():
    check_nesting('{"a": "' + "[" * 1000 + '", "b": "\\"[[["}', "x.json")
    check_nesting('a = "' + "[" * 1000 + "\"\nb = '[[[[' # " + "{" * 1000 + '\nc = """\n' + "[" * 100 + '\n"""\n',
                  "x.toml", syntax="toml")
    assert parse_toml("a = '[[['\nb = [[1], [2]] # [[[\n", "x.toml") == {"a": "[[[", "b": [[1], [2]]}
    check_nesting("[" * 64 + "]" * 64, "x.json")


def test_recursion_error_is_a_backstop(monkeypatch):
    monkeypatch.setattr(_reading, "check_nesting", lambda *a, **k: None)
    with pytest.raises(ArtrackError, match=r"deep\.json: not valid JSON \(nested too deep\)"):
        parse_json("[" * 100000 + "]" * 100000, "deep.json")


def test_a_huge_integer_is_refused_without_converting_it():
    with pytest.raises(ArtrackError, match=r"x\.json: holds an integer of 5000 digits \(more than 100\)"):
        parse_json('{"format_version": ' + "9" * 5000 + "}", "x.json")
    d = parse_json('{"format_version": ' + "9" * 5000 + "}", "x.json", keep_huge=True)
    assert isinstance(d["format_version"], HugeInt) and repr(d["format_version"]) == "<an integer of 5000 digits>"


def test_malformed_json_and_toml_name_the_file():
    with pytest.raises(LibraryError, match=r"^l\.json: not valid JSON \(Expecting value, line 1 column 2\)$"):
        parse_json("[", "l.json", LibraryError)
    with pytest.raises(ConfigError, match=r"^c\.toml: not a valid TOML file \("):
        parse_toml("a = \n", "c.toml", ConfigError)


def test_shorten_bounds_the_echo():
    assert shorten("abc") == "'abc'"
    assert shorten("x" * 1000) == repr("x" * 1000)[:60] + "… (1000 characters)"
    big = list(range(3_000_000))
    s = shorten(big)
    assert s.endswith("(3000000 items)") and len(s) < 100
    assert len(shorten({str(i): [i] * 100 for i in range(1000)})) < 100
    assert shorten(1.5) == "1.5" and shorten(True) == "True"
