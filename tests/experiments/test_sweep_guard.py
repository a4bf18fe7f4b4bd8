"""What a sweep does not trust (issue 15): sealed run files, orphan folders, the lock, the scheduler endpoint."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from artrack.errors import SweepError, SweepSettingsError
from artrack.experiments import sweep as sw
from artrack.experiments.sweep import guard

from .test_sweep import _spec, fake_track


def _row(spec, key, **kw):
    row = {"clip": key.clip, "prior": key.prior, "particles": key.particles, "trial": key.trial,
           "seed": sw.run_seed(spec.seed, key), "error_m": 0.1, "smoothness_m": 0.01, "seconds_per_frame": 0.001,
           "mean_ess": 3.0}
    row.update(kw)
    return row


@pytest.fixture
def store(tmp_path):
    s = _spec()
    st = sw.RunStore(tmp_path / "out")
    st.init(s)
    return s, st


# --------------------------------------------------------------------------- sealed run files
def test_a_sealed_row_is_trusted(store):
    s, st = store
    key = sw.tasks(s)[0]
    st.save(_row(s, key))
    saved = json.loads(st.path(key).read_text())
    assert len(saved["checksum"]) == 64 and len(saved["settings"]) == 16
    assert st.load(key) == _row(s, key)


def _edit(st, key, reseal=False, **changes):
    row = json.loads(st.path(key).read_text())
    row.update(changes)
    if reseal:  # an editor who recomputes the checksum: the other checks still hold
        row["checksum"] = guard._checksum(row)
    st.path(key).write_text(json.dumps(row))


@pytest.mark.parametrize("changes, reseal, why", [
    ({"error_m": 0.2}, False, "checksum"),
    ({"error_m": None}, True, "error_m is None"),
    ({"error_m": [1, 2]}, True, "error_m is"),
    ({"mean_ess": "3"}, True, "mean_ess"),
    ({"seed": 12345}, True, "seed"),
    ({"prior": "tangent"}, True, "file name"),
    ({"particles": True}, True, "file name"),
    ({"settings": "0" * 16}, True, "other settings"),
])
def test_an_edited_run_file_is_not_trusted(store, changes, reseal, why):
    s, st = store
    key = sw.tasks(s)[0]
    st.save(_row(s, key))
    _edit(st, key, reseal, **changes)
    assert st.load(key) is None
    assert why in st.rejected[key]


def test_non_object_and_unreadable_run_files(store):
    s, st = store
    k0, k1 = sw.tasks(s)[:2]
    st.path(k0).write_text("[1, 2, 3]")
    st.path(k1).write_text('{"clip": ')
    assert st.load(k0) is None and st.load(k1) is None
    assert set(st.rejected) == {k0, k1}


def test_the_summary_never_crashes_on_bad_run_files(store):
    s, st = store
    keys = sw.tasks(s)
    for k in keys[:4]:
        st.save(_row(s, k, error_m=0.1 + 0.01 * k.trial))
    _edit(st, keys[0], True, error_m=None)
    _edit(st, keys[1], True, prior="projected")
    rows = sw.read_results(s, st.out)
    assert len(rows) == 2
    sw.write_outputs(s, st.out)
    assert f"Runs: 2 of {len(keys)} done" in (st.out / "report.md").read_text()


# --------------------------------------------------------------------------- orphan folders
def test_a_folder_with_runs_but_no_sweep_json_is_refused_unless_adopted(tmp_path):
    s = _spec()
    st = sw.RunStore(tmp_path / "out")
    st.init(s)
    keys = sw.tasks(s)
    for k in keys:
        st.save(_row(s, k))
    st.settings_path.unlink()
    with pytest.raises(SweepSettingsError, match="--adopt"):
        sw.RunStore(tmp_path / "out").init(s)
    with pytest.raises(SweepSettingsError, match="no sweep.json"):
        sw.plan(s, tmp_path / "out")
    # adopting under the same settings keeps the runs, under other settings keeps none
    assert all(d for _, _, d in sw.plan(s, tmp_path / "out", adopt=True))
    other = _spec(points=101)
    assert not any(d for _, _, d in sw.plan(other, tmp_path / "out", adopt=True))
    st2 = sw.RunStore(tmp_path / "out")
    st2.init(other, adopt=True)
    assert not any(st2.done(k) for k in keys) and len(st2.rejected) == len(keys)


def test_a_rerun_recomputes_and_reports_rejected_files(tmp_path):
    s = _spec(particles=(10,), trials=2)
    out = tmp_path / "out"
    first = sw.run_sweep(s, out, n_workers=1, track_fn=fake_track)
    assert first.ran == first.total and first.rejected == []
    st = sw.RunStore(out)
    keys = sw.tasks(s)
    reference = {k: st.load(k) for k in keys}
    _edit(st, keys[0], True, error_m=None)
    _edit(st, keys[1], False, error_m=0.0)
    st.path(keys[2]).write_text("garbage")
    lines = []
    again = sw.run_sweep(s, out, n_workers=1, track_fn=fake_track, on_status=lines.append)
    assert again.ran == 3 and {k for k, _ in again.rejected} == set(keys[:3])
    assert any("failed their check" in line for line in lines)
    fresh = sw.RunStore(out)
    assert {k: {c: v for c, v in fresh.load(k).items() if c != "seconds_per_frame"} for k in keys} == \
        {k: {c: v for c, v in r.items() if c != "seconds_per_frame"} for k, r in reference.items()}


# --------------------------------------------------------------------------- the lock
def test_a_second_sweep_on_the_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    with guard.SweepLock(out):
        with pytest.raises(SweepError, match=f"in use by another sweep \\(process {os.getpid()}"):
            sw.run_sweep(_spec(), out, n_workers=1, track_fn=fake_track)
    assert not (out / guard.LOCK_NAME).exists()


def test_a_lock_from_a_process_in_another_python_is_refused(tmp_path):
    out = tmp_path / "out"
    code = ("import sys, time; from artrack.experiments.sweep.guard import SweepLock; "
            f"l = SweepLock({str(out)!r}); l.acquire(); print('locked', flush=True); time.sleep(60)")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "locked"
        with pytest.raises(SweepError, match=f"process {p.pid}"):
            guard.SweepLock(out).acquire()
    finally:
        p.kill()
        p.wait()
    with guard.SweepLock(out) as lock:  # the holder died: its lock is stale and taken over
        assert json.loads(lock.path.read_text())["pid"] == os.getpid()


def test_stale_locks_are_taken_over(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    lock = out / guard.LOCK_NAME
    lock.write_text(json.dumps({"pid": p.pid, "host": socket.gethostname(), "process_start": "1"}))
    with guard.SweepLock(out):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    # a reused pid: alive, but started at another time
    lock.write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "process_start": "1"}))
    with guard.SweepLock(out):
        pass
    # another host: never broken automatically
    lock.write_text(json.dumps({"pid": 1, "host": "elsewhere.example", "process_start": "1"}))
    with pytest.raises(SweepError, match="elsewhere.example"):
        guard.SweepLock(out).acquire()


# --------------------------------------------------------------------------- the scheduler endpoint
class _Server:
    """A TCP server on 127.0.0.1 that accepts and then does ``behaviour(conn)``."""

    def __init__(self, behaviour):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.behaviour = behaviour
        self.conns = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            threading.Thread(target=self.behaviour, args=(conn,), daemon=True).start()

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


def _silent(conn):
    time.sleep(30)


def _http_banner(conn):
    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    time.sleep(30)


def _http_server(conn):
    # a real HTTP server speaks only after a request: read one, answer it
    data = conn.recv(65536)
    if data:
        conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
    time.sleep(30)


@pytest.mark.parametrize("behaviour, what", [(_silent, "no Dask handshake within 1 s"),
                                             (_http_banner, "not a Dask scheduler"),
                                             (_http_server, "no Dask handshake within 1 s")])
def test_a_foreign_endpoint_fails_fast(behaviour, what):
    server = _Server(behaviour)
    try:
        t = time.monotonic()
        with pytest.raises(SweepError, match=what):
            with sw.open_client(server.address, timeout=1.0):
                pass
        assert time.monotonic() - t < 10
    finally:
        server.close()


def test_nothing_listening_and_bad_addresses():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(SweepError, match="cannot connect"):
        guard.probe_scheduler(f"tcp://127.0.0.1:{port}", 1.0)
    for bad in ("tcp://nohost", "127.0.0.1:99999", ":8786"):
        with pytest.raises(SweepError, match="address like"):
            guard.probe_scheduler(bad, 1.0)


def test_a_real_scheduler_passes_the_probe():
    import asyncio

    from distributed import Scheduler

    async def main():
        async with Scheduler(port=0, dashboard_address=":0") as s:
            await asyncio.get_running_loop().run_in_executor(None, guard.probe_scheduler, s.address, 5.0)

    asyncio.run(main())
