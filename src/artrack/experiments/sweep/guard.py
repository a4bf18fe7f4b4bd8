"""What a sweep does not take on trust: its run files, a second sweep on the same folder, the scheduler's endpoint.

Run files. Each ``runs/*.json`` is *sealed* when it is written: it carries
``settings`` — a hash of the folder's fingerprint (every setting that changes
a result, and the code) with its clip's file hash — and ``checksum``, the
SHA-256 of its own canonical JSON without that key. :func:`verify` rejects a
file whose checksum or settings do not match, whose clip, prior, particles or
trial differ from its file name, whose seed is not the one the root seed gives
its key, or whose metrics are not finite numbers (``null``, a list, a string).
A rejected file is run again and reported; it never reaches the summary.

Lock. :class:`SweepLock` holds ``DIR/.sweep.lock`` (JSON: pid, host, the
process's start time and the wall-clock time) while a sweep runs; a second
sweep on the folder is refused with who holds it. A lock whose process is dead
— same host, and the pid no longer runs or runs a process started at another
time (a reused pid) — is stale and taken over. A lock from another host is
never broken automatically: the message says which host and pid, and to
remove the file if that sweep is gone.

Scheduler. :func:`probe_scheduler` opens a plain TCP connection to a
``tcp://`` address with a bounded timeout and reads, within the same bound,
the handshake a Dask scheduler sends first: an 8-byte frame length (at most
:data:`MAX_HANDSHAKE` bytes, never what the other end claims) and the frames'
header. An endpoint that accepts and stays silent, or answers with anything
else (an HTTP server's bytes read as a length would ask for exabytes), is a
:class:`SweepError` with the address and what it sent, in seconds.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import struct
import time
from pathlib import Path

from ...errors import SweepError
from .spec import CSV_COLUMNS, RunKey, run_seed
from ...io._files import process_alive as _alive

__all__ = ["settings_token", "seal", "verify", "SweepLock", "probe_scheduler", "connect_client", "MAX_HANDSHAKE", "LOCK_NAME"]

LOCK_NAME = ".sweep.lock"
#: bytes: the largest handshake accepted from a scheduler (Dask's is ~200 bytes of msgpack)
MAX_HANDSHAKE = 64 * 1024
_METRIC_COLUMNS = tuple(c for c in CSV_COLUMNS if c not in ("clip", "prior", "particles", "trial", "seed"))


# --------------------------------------------------------------------------- run files
def settings_token(fingerprint: dict, clip: str) -> str:
    """16 hex digits naming the settings of ``clip``'s runs: the fingerprint without the clip list, and the clip's hash."""
    rest = {k: v for k, v in fingerprint.items() if k != "clips"}
    text = json.dumps(rest, sort_keys=True, default=str) + "\0" + str(fingerprint.get("clips", {}).get(clip))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _checksum(row: dict) -> str:
    body = {k: v for k, v in row.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()


def seal(row: dict, fingerprint: dict) -> dict:
    """``row`` with its ``settings`` token and ``checksum`` (see the module docstring)."""
    out = {k: v for k, v in row.items() if k not in ("settings", "checksum")}
    out["settings"] = settings_token(fingerprint, str(row["clip"]))
    out["checksum"] = _checksum(out)
    return out


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def verify(row, key: RunKey, fingerprint: dict) -> str | None:
    """Why ``row`` cannot be trusted as ``key``'s result under ``fingerprint``; None when it can."""
    if not isinstance(row, dict):
        return f"not a JSON object ({type(row).__name__})"
    missing = [c for c in CSV_COLUMNS if c not in row]
    if missing:
        return f"missing {', '.join(missing)}"
    if row.get("checksum") != _checksum(row):
        return "checksum mismatch (the file was edited or damaged)"
    if row.get("settings") != settings_token(fingerprint, key.clip):
        return "made with other settings or code"
    if (row["clip"], row["prior"]) != (key.clip, key.prior) or not _is_int(row["particles"]) \
            or not _is_int(row["trial"]) or (row["particles"], row["trial"]) != (key.particles, key.trial) \
            or not isinstance(row.get("factor", 0.0), (int, float)) or float(row.get("factor", 0.0)) != key.factor:
        return (f"its content ({row['clip']!r}, {row['prior']!r}, {row['particles']!r}, {row['trial']!r}, "
                f"std factor {row.get('factor', 0.0)!r}) does not match its file name")
    if not _is_int(row["seed"]) or row["seed"] != run_seed(fingerprint.get("seed", 0), key):
        return f"seed {row['seed']!r} is not the run's seed"
    for c in _METRIC_COLUMNS:
        v = row[c]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return f"{c} is {v!r}, not a finite number"
    return None


# --------------------------------------------------------------------------- lock
def _proc_start(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), None when unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[-1].split()[19]  # field 22 (starttime), counted after the command name




class SweepLock:
    """``DIR/.sweep.lock`` held while a sweep runs (see the module docstring); a context manager."""

    def __init__(self, out):
        self.path = Path(out) / LOCK_NAME
        self.held = False

    def _mine(self) -> dict:
        return {"pid": os.getpid(), "host": socket.gethostname(), "process_start": _proc_start(os.getpid()),
                "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}

    def _stale(self, info) -> bool:
        if not isinstance(info, dict) or not _is_int(info.get("pid")):
            # unreadable: written by a process killed mid-write (the link makes that rare); stale once old
            try:
                return time.time() - self.path.stat().st_mtime > 60
            except OSError:
                return True
        if info.get("host") != socket.gethostname():
            return False
        pid = info["pid"]
        if not _alive(pid):
            return True
        start = _proc_start(pid)
        return start is not None and info.get("process_start") is not None and start != info["process_start"]

    def _read(self):
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None

    def acquire(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f"{LOCK_NAME}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(self._mine()) + "\n")
        try:
            for _ in range(3):
                try:
                    os.link(tmp, self.path)  # atomic and exclusive: the lock appears with its content
                    self.held = True
                    return
                except FileExistsError:
                    info = self._read()
                    if not self._stale(info):
                        who = (f"process {info.get('pid')} on {info.get('host')} since {info.get('since')}"
                               if isinstance(info, dict) else "another process")
                        raise SweepError(f"{self.path.parent} is in use by another sweep ({who}); wait for it to "
                                         f"finish, or remove {self.path} if that sweep is no longer running") from None
                    # stale: move it aside (only one taker wins the rename), then try again
                    try:
                        os.replace(self.path, self.path.with_name(f"{LOCK_NAME}.stale.{os.getpid()}"))
                        self.path.with_name(f"{LOCK_NAME}.stale.{os.getpid()}").unlink(missing_ok=True)
                    except OSError:
                        pass
                except OSError as exc:
                    if exc.errno not in (1, 38, 95):  # EPERM, ENOSYS, EOPNOTSUPP: no hard links here
                        raise
                    fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                    with os.fdopen(fd, "w") as fh:
                        fh.write(tmp.read_text())
                    self.held = True
                    return
            raise SweepError(f"could not take the lock {self.path}")
        finally:
            tmp.unlink(missing_ok=True)

    def release(self) -> None:
        if self.held:
            info = self._read()
            if isinstance(info, dict) and info.get("pid") == os.getpid():
                self.path.unlink(missing_ok=True)
            self.held = False

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()
        return False


# --------------------------------------------------------------------------- scheduler
def _host_port(address: str):
    addr = address.strip()
    scheme = "tcp"
    if "://" in addr:
        scheme, addr = addr.split("://", 1)
    if addr.startswith("["):  # [IPv6]:port
        host, _, port = addr[1:].partition("]:")
    else:
        host, _, port = addr.rpartition(":")
    try:
        port_n = int(port)
    except ValueError:
        port_n = -1
    if not host or not 0 < port_n < 65536:
        raise SweepError(f"--scheduler must be an address like tcp://HOST:PORT, got {address!r}")
    return scheme, host, port_n


def _recv_exact(sock: socket.socket, n: int, deadline: float, address: str, got: bytes = b"") -> bytes:
    buf = bytearray(got)
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(n - len(buf), 65536))
        if not chunk:
            raise SweepError(f"the scheduler at {address} closed the connection during the handshake "
                             f"(after {len(buf)} bytes): is it a Dask scheduler?")
        buf += chunk
    return bytes(buf)


def probe_scheduler(address: str, timeout: float = 30.0) -> None:
    """Check that ``address`` answers as a Dask scheduler within ``timeout`` seconds (see the module docstring)."""
    scheme, host, port = _host_port(address)
    if scheme != "tcp":
        return  # tls://, ucx://: left to Dask's own (bounded) connect
    deadline = time.monotonic() + float(timeout)
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except TimeoutError:
        raise SweepError(f"cannot connect to the scheduler at {address}: no answer within {timeout:g} s") from None
    except OSError as exc:
        raise SweepError(f"cannot connect to the scheduler at {address} ({exc.strerror or exc})") from None
    try:
        with sock:
            head = _recv_exact(sock, 8, deadline, address)
            (total,) = struct.unpack("Q", head)
            if not 16 <= total <= MAX_HANDSHAKE:
                raise SweepError(f"{address} is not a Dask scheduler: its first bytes {head!r} are no Dask "
                                 "handshake")
            body = _recv_exact(sock, min(total, 8 * 17), deadline, address)
            (n_frames,) = struct.unpack_from("Q", body)
            if not 1 <= n_frames <= 16 or 8 * (1 + n_frames) > total:
                raise SweepError(f"{address} is not a Dask scheduler: its handshake declares {n_frames} frames")
    except TimeoutError:
        raise SweepError(f"the endpoint at {address} accepted the connection but sent no Dask handshake within "
                         f"{timeout:g} s: is a Dask scheduler listening there?") from None
    except OSError as exc:
        raise SweepError(f"the connection to the scheduler at {address} failed ({exc.strerror or exc})") from None


def connect_client(client_cls, address: str, timeout: float = 30.0):
    """``client_cls(address)`` after :func:`probe_scheduler`, with a hard wall-clock bound on the connection.

    The client is created in a daemon thread; if it has not connected within
    twice ``timeout`` (plus 5 s for its start-up), the sweep gives up with a
    :class:`SweepError` instead of waiting on Dask's own retry loop.
    """
    import threading

    probe_scheduler(address, timeout)
    box = {}

    def connect():
        try:
            box["client"] = client_cls(address, timeout=f"{float(timeout)}s")
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    t = threading.Thread(target=connect, name="artrack-connect", daemon=True)
    t.start()
    t.join(2 * float(timeout) + 5)
    if t.is_alive():
        raise SweepError(f"the Dask client could not connect to {address} within {2 * float(timeout) + 5:g} s")
    if "error" in box:
        exc = box["error"]
        raise SweepError(f"cannot connect to the scheduler at {address} ({type(exc).__name__}: {exc})") from None
    return box["client"]
