"""``artrack view``: a run in the browser — one self-contained HTML file, or served on 127.0.0.1."""

from __future__ import annotations

import http.server
import threading
from pathlib import Path

import typer

from ._common import user_errors
from ._text import PATH_LIMIT, safe
from ._options import OUTPUT, RUN, argument, option, out_option


class _PageHandler(http.server.BaseHTTPRequestHandler):
    """Serves one page at every path (the page's own ``?frame=N`` is read by the page)."""

    page: bytes = b""

    def do_GET(self):  # noqa: N802 (http.server's name)
        path = self.path.split("?", 1)[0]
        if path not in ("/", "/index.html", "/view.html"):
            self.send_error(404, "artrack view serves one page: /view.html")
            return
        self.send_response(200)
        self.send_header("Content-Type", "text/html; charset=utf-8")
        self.send_header("Content-Length", str(len(self.page)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(self.page)

    def log_message(self, *args):  # quiet: the address is printed once, requests are not news
        pass


def make_server(html: str, port: int = 0, host: str = "127.0.0.1") -> http.server.ThreadingHTTPServer:
    """An HTTP server (not started) that serves ``html``; port 0 picks a free one (``server.server_port``)."""
    handler = type("Handler", (_PageHandler,), {"page": html.encode("utf-8")})
    return http.server.ThreadingHTTPServer((host, port), handler)


def serve(server, on_ready=None) -> None:
    """Serve until Ctrl-C (or ``server.shutdown()`` from another thread); always closes the socket."""
    try:
        if on_ready is not None:
            on_ready(server)
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


def _refuse_sweep_folder(folder: Path) -> None:
    """A sweep keeps each run's metrics, not its motion: say how to look at one of its runs instead."""
    from ..errors import ArgumentError

    if (folder / "sweep.json").is_file() and not (folder / "estimate.npz").is_file():
        raise ArgumentError(
            f"{folder} is a sweep folder: its runs keep their metrics only, not the tracked motion. To look at "
            f"one, track it again into a run folder — 'artrack track CLIP --prior P --particles N --seed SEED "
            f"--frames F --sim-points K --sensor-seed S --layers 1 --no-recovery --learn-from-clip [--solver S] "
            f"--out RUN' (the paper protocol's filter) with the run's 'seed' from {folder}/runs/*.json and the "
            f"sweep's settings from {folder}/config.toml gives the same run — then 'artrack view RUN'")


def register(app: typer.Typer) -> None:
    @app.command("view")
    def view(
        run_dir: Path = argument(..., help="Output directory of 'artrack track' (or of 'artrack demo': one of its "
                                           "prior folders)."),
        out: Path | None = out_option(None, "Write the page here (view.html) instead of serving it."),
        max_points: int = option(500, "--max-points", min=0, max=10 ** 7, panel=OUTPUT,
                                 help="At most this many points shown a frame (a random subset; 0: none)."),
        port: int = option(0, "--port", min=0, max=65535, panel=RUN,
                           help="Without --out: the port on 127.0.0.1 (0: a free one)."),
    ):
        """Look at a run in 3-D in the browser: points, estimate with its skin, recorded skeleton, error curve.

        The page is one self-contained HTML file (no network access; open it
        from disk, mail it); VIEW.html?frame=N opens it at frame N. Without
        --out it is served on 127.0.0.1 until Ctrl-C.
        """
        from ..viz.viewer import viewer_html, write_viewer

        with user_errors():
            if out is not None:  # before the run is read: the page never replaces an input or a user's file
                from ._checks import check_writable_file

                check_writable_file(out, [("the run folder", run_dir)])
            _refuse_sweep_folder(run_dir)
            if out is not None:
                path = write_viewer(run_dir, out, max_points=max_points)
                typer.echo(f"wrote {safe(path, PATH_LIMIT)} ({path.stat().st_size / 1024:.0f} kB); open it in a "
                           f"browser (add ?frame=N to open at frame N)")
                return
            html = viewer_html(run_dir, max_points=max_points)
            server = make_server(html, port)
        url = f"http://127.0.0.1:{server.server_port}/view.html"
        typer.echo(f"serving {safe(run_dir, PATH_LIMIT)} at {url} (Ctrl-C stops)")
        serve(server)


def serve_in_thread(html: str, port: int = 0):
    """Start a server on a daemon thread (tests, notebooks); returns ``(server, url)``; ``server.shutdown()``."""
    server = make_server(html, port)
    threading.Thread(target=serve, args=(server,), daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_port}/view.html"
