"""Text from files and paths reaches the terminal shown, never obeyed (issue 34).

A joint name carrying ``ESC ] 0 ; ... BEL`` must not retitle the terminal, ``[blink]`` in a clip's name must not be
Rich markup, an ``--out`` path holding ``[/b]`` must not raise after the run is saved, a clip whose file name is
not UTF-8 must track and be saved, and values echoed in errors are shortened.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.cli._text import MESSAGE_LIMIT, NAME_LIMIT, markup_safe, safe
from artrack.errors import short
from artrack.viz._text import figure_text

from ..io.bvh_corpus import make_bvh, write

runner = CliRunner()

TITLE = "\x1b]0;pwned\x07"  # OSC 0: set the terminal's title
CLEAR = "\x1b[2J"
RUN_FILES = {"metrics.json", "estimate.npz", "estimate.bvh", "config.toml", "error.png"}


def raw_controls(text: str) -> list:
    """The characters of ``text`` that a terminal would obey: C0 but newline and tab, DEL, C1."""
    return [c for c in text if (ord(c) < 0x20 and c not in "\n\t") or 0x7F <= ord(c) <= 0x9F]


def run_cli(*args, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m artrack ARGS`` (bytes arguments allowed); stdout and stderr as bytes."""
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1"}
    env.pop("FORCE_COLOR", None)
    r = subprocess.run([sys.executable, "-m", "artrack", *args], capture_output=True, timeout=timeout, env=env)
    return r


def decoded(r: subprocess.CompletedProcess) -> tuple[str, str]:
    """stdout and stderr as text: both must be valid UTF-8 and hold no raw control character."""
    out, err = r.stdout.decode("utf-8"), r.stderr.decode("utf-8")
    assert raw_controls(out) == [] and raw_controls(err) == [], (out, err)
    return out, err


@pytest.fixture(scope="module")
def clip_bytes() -> bytes:
    """The built-in motion as the bytes of a BVH file (a clip ``artrack track`` can track)."""
    import tempfile

    from artrack import default_motion, write_bvh

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "builtin.bvh"
        write_bvh(path, default_motion())
        return path.read_bytes()


# --- safe(), markup_safe(), short(), figure_text() -------------------------------------------------------------

def test_safe_shows_an_osc_title_sequence_escaped():
    assert safe(f"Chest{TITLE}") == "Chest\\x1b]0;pwned\\x07"


def test_safe_shows_clear_screen_colour_cr_del_and_c1():
    assert safe(CLEAR) == "\\x1b[2J"
    assert safe("\x1b[31mred\x1b[0m") == "\\x1b[31mred\\x1b[0m"
    assert safe("a\rb\x7fc") == "a\\x0db\\x7fc"
    assert safe("x\x9b2Jy") == "x\\x9b2Jy"  # C1 CSI: an escape sequence in one character
    assert safe("line\nbreak\ttab") == "line\\x0abreak\\x09tab"  # one line, always


def test_safe_shows_non_utf8_bytes_of_a_file_name():
    name = os.fsdecode(b"clip\xff\xfe.bvh")
    assert safe(name) == "clip\\xff\\xfe.bvh"
    assert safe(b"clip\xff.bvh") == "clip\\xff.bvh"
    assert safe(Path(name)) == "clip\\xff\\xfe.bvh"
    safe(name).encode("utf-8")  # writable by any UTF-8 terminal


def test_safe_shows_invisible_reordering_characters():
    assert safe("abc\u202eexe.bvh") == "abc\\u202eexe.bvh"
    assert safe("a\u200bb") == "a\\u200bb"


def test_safe_keeps_ordinary_text_and_unicode():
    assert safe("Müller/Gehen (1) — δ.bvh") == "Müller/Gehen (1) — δ.bvh"
    assert safe("[blink]x[/blink]") == "[blink]x[/blink]"  # markup is plain text for typer.echo


def test_safe_shortens_a_20_mb_name_quickly():
    text = "J" * 20_000_000
    shown = safe(text)
    assert len(shown) < NAME_LIMIT + 40
    assert shown.startswith("J" * 100) and shown.endswith("… (20000000 characters)")
    assert len(safe(text, 50)) < 50 + 40


def test_safe_never_cuts_inside_an_escape():
    shown = safe("\x1b" * 100, limit=10)
    assert shown == "\\x1b\\x1b… (100 characters)"


def test_markup_safe_prints_markup_literally_through_rich():
    from rich.console import Console

    console = Console(record=True, width=200, color_system=None)
    console.print(markup_safe("[blink]x[/blink] [/b] [bold red]y"))
    console.print(markup_safe(f"[b]{TITLE}"))
    text = console.export_text()
    assert "[blink]x[/blink] [/b] [bold red]y" in text
    assert "[b]\\x1b]0;pwned\\x07" in text and raw_controls(text) == []


def test_short_cuts_long_values_and_large_containers():
    assert short("abc") == "'abc'"
    assert short("\x1b]0;t\x07") == "'\\x1b]0;t\\x07'"
    s = short("n" * 20_000_000)
    assert len(s) < 80 + 40 and s.endswith("… (20000000 characters)")
    s = short(list(range(3_000_000)))
    assert len(s) < 80 + 40 and s.startswith("[0, 1, 2") and s.endswith("… (3000000 items)")
    assert short([1, 2]) == "[1, 2]" and short((1,)) == "(1,)" and short({"a": 1}) == "{'a': 1}"
    nested = []
    for _ in range(5000):
        nested = [nested]
    assert len(short(nested)) < 120  # no RecursionError


def test_figure_text_is_literal_for_matplotlib():
    assert figure_text("a$b$") == "a\\$b\\$"
    assert figure_text(os.fsdecode(b"clip\xff")) == "clip\\xff"
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure()
    FigureCanvasAgg(fig)
    fig.suptitle(figure_text(os.fsdecode(b"a$\\undefinedmacro$\xff\x1b")))
    fig.canvas.draw()  # neither mathtext nor the font code raises


# --- the one-line error ---------------------------------------------------------------------------------------

def test_an_error_carrying_a_huge_hostile_name_is_one_short_safe_line():
    import typer

    from artrack.cli._common import user_errors
    from artrack.errors import ArtrackError

    sub = typer.Typer()

    @sub.command()
    def boom():
        with user_errors():
            raise ArtrackError(f"clip.bvh: joint {TITLE}{CLEAR}\n[/b]" + "x" * 20_000_000)

    r = CliRunner().invoke(sub, [])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and r.output.startswith("error: ")
    assert raw_controls(r.output) == []
    assert "\\x1b]0;pwned\\x07\\x1b[2J\\x0a[/b]" in r.output
    assert len(r.output) < MESSAGE_LIMIT + 60


def test_a_bvh_warning_is_shown_escaped():
    import warnings

    import typer

    from artrack.cli._common import user_errors
    from artrack.errors import BVHWarning

    sub = typer.Typer()

    @sub.command()
    def warn():
        with user_errors():
            warnings.warn(f"x.bvh: joint {TITLE}", BVHWarning, stacklevel=1)

    r = CliRunner().invoke(sub, [])
    assert r.exit_code == 0 and "warning: x.bvh: joint \\x1b]0;pwned\\x07" in r.output
    assert raw_controls(r.output) == []


def test_a_progress_bar_description_is_not_markup(monkeypatch):
    from artrack.cli._common import ProgressBar

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    with ProgressBar(2, f"tracking [/b]{TITLE}", True) as bar:  # a MarkupError before the fix
        bar()
        bar()
        assert bar.enabled and bar._p.tasks[0].description == "tracking [/b]\\x1b]0;pwned\\x07"


# --- artrack inspect ------------------------------------------------------------------------------------------

def _hostile_inspect_file(tmp_path) -> Path:
    text = make_bvh("secondlife", frames=2)
    text = text.replace("abdomen", f"abdomen{TITLE}{CLEAR}\x1b[31mred\x9b0m")  # not a model point: stays a joint
    text = text.replace("lCollar", "[blink]lCollar[/blink]")
    name = os.fsencode(tmp_path) + b"/[b]clip\x1b[2J.bvh"
    with open(name, "wb") as fh:
        fh.write(text.encode())
    return Path(os.fsdecode(name))


def test_inspect_prints_hostile_joint_names_escaped(tmp_path):
    path = _hostile_inspect_file(tmp_path)
    r = run_cli("inspect", os.fsencode(path))
    out, err = decoded(r)
    assert r.returncode == 0, (out, err)
    assert "abdomen\\x1b]0;pwned\\x07\\x1b[2J\\x1b[31mred\\x9b0m" in out
    assert "[blink]lCollar[/blink]" in out
    assert "[b]clip\\x1b[2J.bvh" in out
    assert out.rstrip().endswith("built")


def test_inspect_json_escapes_hostile_names(tmp_path):
    path = _hostile_inspect_file(tmp_path)
    r = run_cli("inspect", os.fsencode(path), "--json")
    out, _ = decoded(r)
    assert r.returncode == 0
    names = [j["name"] for j in json.loads(out)["tree"]]
    assert f"abdomen{TITLE}{CLEAR}\x1b[31mred\x9b0m" in names  # exact in the data, escaped on the wire


def test_inspect_of_a_20_mb_joint_name_prints_it_short(tmp_path):
    text = make_bvh("secondlife", frames=2).replace("abdomen", "A" * 20_000_000)
    path = write(tmp_path, text)
    r = runner.invoke(app, ["inspect", str(path)])
    assert r.exit_code == 0, r.output[:2000]
    assert "… (20000000 characters)" in r.output
    assert len(r.output) < 20_000 and max(len(line) for line in r.output.splitlines()) < 2 * NAME_LIMIT + 100


# --- artrack track --------------------------------------------------------------------------------------------

def test_track_of_a_markup_named_clip_into_a_markup_out_path(tmp_path, clip_bytes, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a short --out, printed whole in the summary's table
    clip = tmp_path / "[blink]rich.bvh"
    clip.write_bytes(clip_bytes)
    out = Path("o[/b]x")
    r = runner.invoke(app, ["track", str(clip), "--frames", "3", "--particles", "20", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "[blink]rich" in r.output and "o[/b]x" in r.output
    assert raw_controls(r.output) == []
    assert RUN_FILES <= {p.name for p in out.iterdir()}


def test_track_of_a_non_utf8_clip_name_is_saved_whole(tmp_path, clip_bytes):
    name = os.path.join(os.fsencode(tmp_path), b"clip\xff.bvh")
    with open(name, "wb") as fh:
        fh.write(clip_bytes)
    out = tmp_path / "run"
    r = run_cli("track", name, "--frames", "3", "--particles", "20", "--out", os.fsencode(out))
    stdout, stderr = decoded(r)
    assert r.returncode == 0, (stdout, stderr)
    assert "clip\\xff" in stdout
    assert RUN_FILES <= {p.name for p in out.iterdir()}
    assert json.loads((out / "metrics.json").read_text())["clip"] == os.fsdecode(b"clip\xff")
    assert "bvh = " in (out / "config.toml").read_text(encoding="utf-8")


def test_track_of_a_clip_named_like_mathtext(tmp_path, clip_bytes):
    clip = tmp_path / "a$\\undefinedmacro{$.bvh"
    clip.write_bytes(clip_bytes)
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(clip), "--frames", "3", "--particles", "20", "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    assert RUN_FILES <= {p.name for p in out.iterdir()}


def test_a_figure_that_fails_does_not_lose_the_run(tmp_path, clip_bytes, monkeypatch):
    import artrack.viz.track as viz_track

    def broken(result, path, title=None):
        raise RuntimeError("the plotting library failed")

    monkeypatch.setattr(viz_track, "plot_error_curves", broken)
    clip = tmp_path / "clip.bvh"
    clip.write_bytes(clip_bytes)
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(clip), "--frames", "3", "--particles", "20", "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    assert "the run is saved in" in r.output and "error.png" in r.output and "failed" in r.output
    assert RUN_FILES - {"error.png"} <= {p.name for p in out.iterdir()}
    from artrack.io.rundir import load_run

    assert load_run(out).positions.shape[0] == 3


# --- option ranges name the option ----------------------------------------------------------------------------

@pytest.mark.parametrize("args, option", [
    (["track", "CLIP", "--seed", "-1"], "--seed"),
    (["track", "CLIP", "--layers", "2000"], "--layers"),
    (["track", "CLIP", "--layers", "0"], "--layers"),
    (["demo", "--seed", "-1"], "--seed"),
    (["track", "CLIP", "--sensor-seed", "-1"], "--sensor-seed"),
    (["samples", "CLIP", "--seed", "-1"], "--seed"),
    (["learn", "CLIP", "--seed", "-1"], "--seed"),
    (["sweep", "CLIP", "--seed", "-1"], "--seed"),
    (["study", "CLIP", "--seed", "-1"], "--seed"),
])
def test_out_of_range_options_are_refused_naming_the_option(tmp_path, clip_bytes, args, option):
    clip = tmp_path / "clip.bvh"
    clip.write_bytes(clip_bytes)
    out = tmp_path / "out"
    args = [str(clip) if a == "CLIP" else a for a in args] + ["--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert option in r.output and "Traceback" not in r.output
    assert "diffusion" not in r.output
    assert not out.exists()


@pytest.mark.parametrize("line, key", [("layers = 2000", "'layers'"), ("seed = -1", "'seed'")])
def test_out_of_range_config_values_are_refused_naming_the_key(tmp_path, clip_bytes, line, key):
    clip = tmp_path / "clip.bvh"
    clip.write_bytes(clip_bytes)
    config = tmp_path / "c.toml"
    config.write_text(line + "\n")
    out = tmp_path / "out"
    r = runner.invoke(app, ["track", str(clip), "--config", str(config), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert r.output.startswith("error: ") and "c.toml" in r.output and key in r.output
    assert "diffusion" not in r.output and not out.exists()


def test_artracks_own_warnings_print_as_one_warning_line_without_the_source(capsys):
    import warnings

    from artrack.cli._common import user_errors
    from artrack.tracking.clip import OutOfViewWarning

    with user_errors():
        warnings.warn("the subject leaves the view in 3 frames", OutOfViewWarning)
    err = capsys.readouterr().err
    assert err.strip() == "warning: the subject leaves the view in 3 frames"
