"""``artrack view``: the page written to a file, and served on 127.0.0.1."""

from __future__ import annotations

import threading
import urllib.error
import urllib.request

import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.cli import view as view_cli
from artrack.tracking.config import TrackConfig
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking
from artrack.io.rundir import save_run

runner = CliRunner()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    clip = prepare_clip(None, 5, points=150)
    result = run_tracking(clip, TrackConfig.paper(prior="angular", particles=10), 0)
    return save_run(tmp_path_factory.mktemp("run") / "run", result, clip)


def test_view_writes_one_html_file(run_dir, tmp_path):
    out = tmp_path / "view.html"
    res = runner.invoke(app, ["view", str(run_dir), "--out", str(out), "--max-points", "50"])
    assert res.exit_code == 0, res.output
    assert str(out) in res.output and "?frame=N" in res.output
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>") and "artrack-blob" in html


def test_view_of_a_folder_that_is_no_run_is_a_clear_error(tmp_path):
    res = runner.invoke(app, ["view", str(tmp_path), "--out", str(tmp_path / "v.html")])
    assert res.exit_code == 2 and "error:" in res.output and "estimate.npz" in res.output


def test_view_of_a_sweep_folder_says_how_to_see_one_of_its_runs(tmp_path):
    (tmp_path / "sweep.json").write_text("{}")
    res = runner.invoke(app, ["view", str(tmp_path)])
    assert res.exit_code == 2 and "sweep folder" in res.output and "artrack track" in res.output


def test_the_server_serves_the_page(run_dir, monkeypatch):
    """The command without --out: a server on 127.0.0.1 (a free port) that a browser can fetch the page from."""
    started = {}
    ready = threading.Event()
    real_serve = view_cli.serve

    def serve(server, on_ready=None):
        started["server"] = server
        ready.set()
        real_serve(server)

    monkeypatch.setattr(view_cli, "serve", serve)
    result = {}
    worker = threading.Thread(target=lambda: result.setdefault("res", runner.invoke(app, ["view", str(run_dir)])),
                              daemon=True)
    worker.start()
    try:
        assert ready.wait(60), "the server did not start"
        server = started["server"]
        host, port = server.server_address[:2]
        assert host == "127.0.0.1" and port > 0
        url = f"http://127.0.0.1:{port}/view.html?frame=2"
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and r.headers["Content-Type"].startswith("text/html")
            page = r.read().decode()
        assert "artrack-blob" in page and "Content-Security-Policy" in page
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/elsewhere", timeout=10)
        assert err.value.code == 404
    finally:
        if "server" in started:
            started["server"].shutdown()
        worker.join(30)
    assert not worker.is_alive()
    res = result["res"]
    assert res.exit_code == 0, res.output
    assert f"http://127.0.0.1:{port}/view.html" in res.output
