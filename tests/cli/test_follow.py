"""``artrack track --points DIR --follow``: a folder filled one frame at a time, stopped by SIGINT or by --idle.

The command runs in a subprocess (it waits on a folder; a test that hung would never end): every wait here is
bounded, and every frame the test writes must be in the run folder, which ``load_run`` and ``artrack view``
read. Frames are written the two ways a camera's software does: written under a hidden name and renamed into
place, or written in place in two halves with a pause (the reader must wait until the file stops changing).
"""

from __future__ import annotations

import io
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

#: bounds on every wait: the start (imports, Numba's cache) and a whole run of a few frames on a loaded machine
START_S, RUN_S = 180, 400


def _clouds(n: int):
    from artrack.experiments.strangers import simulate_stranger

    return simulate_stranger(None, frames=n, cameras=3)["clouds"]


def _npy(cloud) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(cloud, float))
    return buf.getvalue()


def _write_renamed(folder: Path, name: str, cloud) -> None:
    tmp = folder / f".{name}.partial"
    tmp.write_bytes(_npy(cloud))
    os.replace(tmp, folder / name)


def _write_in_halves(folder: Path, name: str, cloud, pause: float = 0.6) -> None:
    data = _npy(cloud)
    with open(folder / name, "wb") as fh:
        fh.write(data[: len(data) // 2])
        fh.flush()
        time.sleep(pause)  # longer than two looks: the half file looks complete, and is not
        fh.write(data[len(data) // 2:])


def _start(folder: Path, out: Path, *extra):
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    proc = subprocess.Popen([sys.executable, "-m", "artrack", "track", "--points", str(folder), "--follow",
                             "--out", str(out), "-n", "30", "--max-points", "500", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines: queue.Queue = queue.Queue()
    for stream in (proc.stdout, proc.stderr):
        threading.Thread(target=lambda s=stream: [lines.put(x) for x in s], daemon=True).start()
    return proc, lines


def _wait_for(lines: queue.Queue, text: str, seen: list, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            line = lines.get(timeout=1.0)
        except queue.Empty:
            continue
        seen.append(line)
        if text in line:
            return
    raise AssertionError(f"no {text!r} within {timeout} s; output so far: {''.join(seen)}")


def _finish(proc, lines, seen, timeout):
    try:
        rc = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(f"--follow did not end within {timeout} s: {''.join(seen)}") from None
    time.sleep(0.2)
    while not lines.empty():
        seen.append(lines.get())
    return rc, "".join(seen)


def _check_run(out: Path, frames: int, stopped: str, tmp_path: Path):
    from typer.testing import CliRunner

    from artrack.cli.app import app
    from artrack.io.rundir import load_run

    assert {p.name for p in out.iterdir()} >= {"metrics.json", "estimate.npz", "estimate.bvh", "config.toml",
                                               ".artrack-run"}
    run = load_run(out)
    assert run.positions.shape[0] == frames and len(run.points) == frames and run.theta.shape[0] == frames
    f = run.metrics["follow"]
    assert f["frames_seen"] == frames and f["frames_tracked"] == frames and f["stopped"] == stopped
    assert len(run.metrics["fit_share_per_frame"]) == frames - 1 and run.metrics["frames"] == frames
    page = tmp_path / "view.html"
    r = CliRunner().invoke(app, ["view", str(out), "--out", str(page)])
    assert r.exit_code == 0, r.output
    assert page.stat().st_size > 0


@pytest.mark.slow
def test_follow_a_folder_filled_one_frame_at_a_time_stopped_by_sigint(tmp_path):
    clouds = _clouds(8)
    folder, out = tmp_path / "camera", tmp_path / "run"
    folder.mkdir()
    (folder / "notes.txt").write_text("not a frame: ignored")
    proc, lines = _start(folder, out, "--idle", "60")
    seen: list = []
    try:
        _wait_for(lines, "following", seen, START_S)  # the SIGINT handler is in place from here
        for t, cloud in enumerate(clouds):
            if t in (2, 6):
                _write_in_halves(folder, f"frame{t}.npy", cloud)
            else:
                _write_renamed(folder, f"frame{t}.npy", cloud)
            time.sleep(0.3)
        proc.send_signal(signal.SIGINT)  # every frame is complete on disk: all of them are tracked
        rc, text = _finish(proc, lines, seen, RUN_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert rc == 0, text
    assert "stopping: tracking the frames already complete" in text
    assert "frames/s, fit" in text and "ended (interrupt): 8 frames tracked of 8 that arrived" in text
    _check_run(out, 8, "interrupt", tmp_path)


@pytest.mark.slow
def test_follow_ends_by_itself_after_idle_seconds(tmp_path):
    clouds = _clouds(6)
    folder, out = tmp_path / "camera", tmp_path / "run"
    folder.mkdir()
    for t, cloud in enumerate(clouds):
        _write_renamed(folder, f"f{t}.npy", cloud)
    proc, lines = _start(folder, out, "--idle", "2")
    seen: list = []
    try:
        rc, text = _finish(proc, lines, seen, START_S + RUN_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert rc == 0, text
    assert "ended (idle): 6 frames tracked of 6 that arrived" in text
    _check_run(out, 6, "idle", tmp_path)
    # the same frames tracked as a finished folder: the live run is the same run, frame for frame
    batch = tmp_path / "batch"
    r = subprocess.run([sys.executable, "-m", "artrack", "track", "--points", str(folder), "--out", str(batch),
                        "-n", "30", "--max-points", "500", "-q"], capture_output=True, text=True, timeout=RUN_S)
    assert r.returncode == 0, r.stderr
    with np.load(out / "estimate.npz") as live, np.load(batch / "estimate.npz") as whole:
        for key in ("positions", "theta", "points", "counts", "fit_share", "to_canonical"):
            if key in whole:
                np.testing.assert_allclose(live[key], whole[key], rtol=0, atol=1e-9, err_msg=key)
