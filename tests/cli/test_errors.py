"""The command line's error contract: bad input → 'error: ...' and exit 2; a bug → one line and exit 1;
a traceback only with --debug."""

from __future__ import annotations

import subprocess
import sys

import pytest

from artrack.cli import run
from artrack.cli import _common


@pytest.fixture(autouse=True)
def _no_debug_left_behind():
    yield
    _common.set_debug(False)


def _run(capsys, *args):
    with pytest.raises(SystemExit) as exc:
        run(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out + out.err


def test_bad_input_is_a_message_and_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\n OFFSET 0 0\n")
    code, text = _run(capsys, "covariance", str(bad))
    assert code == 2
    assert text.startswith("error: ") and str(bad) in text
    assert "Traceback" not in text


def test_a_bug_is_one_line_and_exit_1_unless_debug(capsys, monkeypatch):
    def broken(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("artrack.tracking.clip.prepare_clip", broken)
    code, text = _run(capsys, "covariance")
    assert code == 1, text
    assert "internal error: ZeroDivisionError: a bug" in text and "Traceback" not in text
    with pytest.raises(ZeroDivisionError):
        run(["--debug", "covariance"])


def test_debug_shows_the_traceback_of_bad_input(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("not a bvh\n")
    exe = [sys.executable, "-c", "from artrack.cli import run; run()"]
    plain = subprocess.run(exe + ["covariance", str(bad)], capture_output=True, text=True, timeout=120)
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    debug = subprocess.run(exe + ["--debug", "covariance", str(bad)], capture_output=True, text=True, timeout=120)
    assert debug.returncode != 0 and "Traceback" in debug.stderr and "BVHError" in debug.stderr
