"""A log and its layout served on loopback the way a web viewer reads them (``cosim view``).

Foxglove's and Lichtblick's *remote file* source read an MCAP by HTTP ranges from another origin, so
the server answers ``Range`` requests (one range, ``206 Partial Content``) and sends CORS headers,
including Chrome's private-network preflight answer (a page on ``https://app.foxglove.dev`` reading
``http://127.0.0.1``). It serves the files it is given by name and nothing else: no folder listing,
no path below them. A static viewer build (a Lichtblick ``web`` folder) is served by a second server
of the standard library's own handler, confined to that folder.
"""

from __future__ import annotations

import functools
import mimetypes
import re
import socket
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote, urlencode

from ..errors import ScenarioError

_RANGE = re.compile(r"bytes=(\d*)-(\d*)$")
_CHUNK = 1 << 16


def byte_range(header: str | None, size: int) -> tuple[int, int] | None:
    """The ``(first, last)`` bytes (inclusive) a ``Range`` header asks of a file of ``size`` bytes; None
    for the whole file (no header, or a form this server does not serve, such as several ranges).
    ValueError where the range lies outside the file (answered 416)."""
    m = _RANGE.match(header.strip()) if header else None
    if m is None or m.group(1) == m.group(2) == "":
        return None
    first, last = m.group(1), m.group(2)
    if first == "":  # the last N bytes
        n = int(last)
        if n == 0:
            raise ValueError("an empty suffix range")
        return max(0, size - n), size - 1
    a, b = int(first), int(last) if last else size - 1
    if a >= size or b < a:
        raise ValueError(f"bytes {a}-{b} of a file of {size}")
    return a, min(b, size - 1)


class _FilesHandler(BaseHTTPRequestHandler):
    """GET/HEAD/OPTIONS of the files named in ``files`` (URL name -> path), with Range and CORS."""

    files: dict[str, Path] = {}
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: object) -> None:  # a viewer makes hundreds of range requests
        pass

    def _cors(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Access-Control-Allow-Methods", "GET, HEAD, OPTIONS")
        self.send_header("Access-Control-Allow-Headers", "range")
        self.send_header("Access-Control-Expose-Headers", "Accept-Ranges, Content-Length, Content-Range")
        self.send_header("Access-Control-Allow-Private-Network", "true")

    def do_OPTIONS(self) -> None:
        self.send_response(HTTPStatus.NO_CONTENT)
        self._cors()
        self.send_header("Content-Length", "0")
        self.end_headers()

    def do_HEAD(self) -> None:
        self._answer(body=False)

    def do_GET(self) -> None:
        self._answer(body=True)

    def _answer(self, body: bool) -> None:
        path = self.files.get(unquote(self.path.split("?", 1)[0]).lstrip("/"))
        if path is None or not path.is_file():
            self.send_error(HTTPStatus.NOT_FOUND)
            return
        size = path.stat().st_size
        try:
            span = byte_range(self.headers.get("Range"), size)
        except ValueError:
            self.send_response(HTTPStatus.REQUESTED_RANGE_NOT_SATISFIABLE)
            self._cors()
            self.send_header("Content-Range", f"bytes */{size}")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return
        first, last = span if span is not None else (0, size - 1)
        self.send_response(HTTPStatus.OK if span is None else HTTPStatus.PARTIAL_CONTENT)
        self._cors()
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Content-Type", mimetypes.guess_type(path.name)[0] or "application/octet-stream")
        self.send_header("Content-Length", str(last - first + 1))
        if span is not None:
            self.send_header("Content-Range", f"bytes {first}-{last}/{size}")
        self.end_headers()
        if body:
            self._send_bytes(path, first, last - first + 1)

    def _send_bytes(self, path: Path, offset: int, count: int) -> None:
        with path.open("rb") as f:
            f.seek(offset)
            while count > 0:
                chunk = f.read(min(_CHUNK, count))
                if not chunk:
                    break
                try:
                    self.wfile.write(chunk)
                except (BrokenPipeError, ConnectionResetError):  # the viewer cancelled a read it no longer needs
                    return
                count -= len(chunk)


class _QuietStaticHandler(SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request: socket.socket | tuple[bytes, socket.socket], client_address: Any) -> None:
        """A viewer that drops a connection (a cancelled range read) is no error; anything else is."""
        import sys

        if not isinstance(sys.exc_info()[1], (ConnectionResetError, BrokenPipeError)):
            super().handle_error(request, client_address)


class Served:
    """HTTP servers on loopback, each on its own thread; :meth:`close` stops them (a context manager)."""

    def __init__(self, host: str = "127.0.0.1"):
        self.host = host
        self._servers: list[_Server] = []

    def _start(self, handler: type[BaseHTTPRequestHandler] | functools.partial, port: int) -> str:
        try:
            server = _Server((self.host, port), handler)
        except OSError as exc:
            raise ScenarioError(f"cannot serve on {self.host}:{port}: {exc.strerror}") from None
        threading.Thread(target=server.serve_forever, name="cosim-view", daemon=True).start()
        self._servers.append(server)
        return f"http://{self.host}:{server.server_address[1]}"

    def files(self, files: dict[str, Path], port: int = 0) -> str:
        """Serve ``files`` (URL name -> path) with Range and CORS; the base URL."""
        handler = type("FilesHandler", (_FilesHandler,), {"files": dict(files)})
        return self._start(handler, port)

    def folder(self, folder: Path, port: int = 0) -> str:
        """Serve a static folder (a viewer's build) as it is; the base URL."""
        return self._start(functools.partial(_QuietStaticHandler, directory=str(folder)), port)

    def close(self) -> None:
        for s in self._servers:
            s.shutdown()
            s.server_close()
        self._servers.clear()

    def __enter__(self) -> "Served":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def viewer_url(app: str, log_url: str, layout_url: str | None = None, time: float | None = None) -> str:
    """The URL that opens ``log_url`` in the Foxglove or Lichtblick web app at ``app``: the remote-file
    source, the layout imported and selected (``layoutUrl``, Lichtblick), a seek to ``time`` s."""
    query: dict[str, str] = {"ds": "remote-file", "ds.url": log_url}
    if layout_url:
        query["layoutUrl"] = layout_url
    if time is not None:
        query["time"] = f"{time:g}"
    return f"{app.rstrip('/')}/?{urlencode(query, quote_via=quote, safe=':/')}"


def viewer_folder(given: str | None) -> Path | None:
    """The viewer build named by ``--viewer`` or ``COSIM_VIEWER``: a folder with an ``index.html``."""
    if not given:
        return None
    folder = Path(given).expanduser()
    if not (folder / "index.html").is_file():
        raise ScenarioError(f"--viewer {given}: not a web viewer's build (no index.html in that folder)")
    return folder
