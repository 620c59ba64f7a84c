"""The viewer's HTTP server: a page, its static files, a run folder's files, refine and edit.

Routes (every other path is 404)::

    GET  /                          the page (static/index.html)
    GET  /static/<file>             the page's own files, three.js among them
    GET  /api/runs                  the runs of this session: the one opened, then refinements
    GET  /api/runs/<k>              what the page shows of run k (primitives, metrics, files)
    GET  /runs/<k>/<file>           a file of run k's folder (top-level regular files only)
    POST /api/runs/<k>/refine       {"id": <primitive id>}: multiscale on it, into a new folder
    POST /api/runs/<k>/edit         {"primitives": [...]}: save them, metrics recomputed, into a
                                    new folder (see lightsq.viewer.edit)

Security
--------
* Binds 127.0.0.1 only.
* Requests whose ``Host`` is not ``localhost``, ``127.0.0.1`` or ``[::1]`` (any port) get
  403: a page on another site cannot reach the server through DNS rebinding. A POST
  whose ``Origin`` is present and not one of those gets 403 too.
* Files are looked up by exact name in tables made from the static folder and the run
  folders, never by joining a path: a path with ``..``, a backslash, an absolute or
  encoded traversal (``%2e%2e``, ``%2f``) simply names nothing, and gets 404.
* Refine: any method but POST gets 405; a body that is not JSON ``{"id": <int>}`` naming
  a primitive of that run gets 400 with a message (so does one over :data:`MAX_BODY`
  bytes or nested deeper than :data:`MAX_DEPTH`, before it is parsed); a run whose
  pipeline has no multiscale node gets 501.
* Edit: the same, with a body ``{"primitives": [...]}`` of at most :data:`MAX_EDIT_BODY`
  bytes nested at most :data:`MAX_EDIT_DEPTH` deep; primitives that fail validation (the
  schema, non-finite numbers, ε out of range, a rotation that is not one) get 400 naming
  the first problem.
* One refine or edit at a time: another one meanwhile gets 409.
* Resources: a connection idle for :data:`IDLE_TIMEOUT_S` is closed; at most
  :data:`MAX_THREADS` connections are served at once (more are closed at once); a client
  that goes away mid-answer (broken pipe, reset) is logged at debug level, without a
  traceback.
"""

from __future__ import annotations

import base64
import hashlib
import json
import logging
import re
import shutil
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

from . import runs as runs_mod
from . import derived
from .bodies import EXPECT, MAX_BODY, MAX_DEPTH, MAX_EDIT_BODY, MAX_EDIT_DEPTH, read_json
from .edit import edit as save_edit
from .derived import RunError
from .runs import RunFolder

log = logging.getLogger("lightsq.viewer")

STATIC = Path(__file__).resolve().parent / "static"
LOCAL_HOSTS = ("localhost", "127.0.0.1", "::1")
#: Seconds a connection may stay silent before it is closed.
IDLE_TIMEOUT_S = 30.0
#: Most connections served at once.
MAX_THREADS = 32
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".json": "application/json",
          ".glb": "model/gltf-binary", ".usda": "text/plain; charset=utf-8",
          ".log": "text/plain; charset=utf-8", ".txt": "text/plain; charset=utf-8",
          ".md": "text/plain; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}
_RUN_FILE = re.compile(r"^/runs/(\d{1,6})/([^/]+)$")
_RUN_API = re.compile(r"^/api/runs/(\d{1,6})(?:/(refine|edit))?$")


def _static_table() -> dict[str, Path]:
    """``relative/posix/path -> file`` for every regular file under the static folder."""
    return {p.relative_to(STATIC).as_posix(): p for p in sorted(STATIC.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def _import_map_hash(index: bytes) -> str:
    """CSP hash of the page's inline import map (the only inline script)."""
    m = re.search(rb'<script type="importmap">(.*?)</script>', index, re.S)
    return "'sha256-" + base64.b64encode(hashlib.sha256(m.group(1)).digest()).decode() + "'" if m else ""


class Viewer:
    """The state of one viewer session: its runs and the lock that lets one refine or
    edit run at a time."""

    def __init__(self, run: RunFolder, refine=None, edit=None):
        self.runs: list[RunFolder] = [run]
        self.static = _static_table()
        self.refine_fn = refine or runs_mod.refine
        self.edit_fn = edit or save_edit
        self.busy = threading.Lock()
        self.in_flight: Path | None = None  # the folder a running refine or edit is filling
        self._runs_lock = threading.Lock()
        index = self.static["index.html"].read_bytes()
        self.csp = ("default-src 'self'; script-src 'self' " + _import_map_hash(index) +
                    "; img-src 'self' blob: data:; connect-src 'self' blob: data:; style-src 'self'; "
                    "object-src 'none'; base-uri 'none'; frame-ancestors 'none'; form-action 'none'")

    def run(self, k: int) -> RunFolder | None:
        with self._runs_lock:
            return self.runs[k] if 0 <= k < len(self.runs) else None

    def add(self, run: RunFolder) -> int:
        with self._runs_lock:
            self.runs.append(run)
            return len(self.runs) - 1

    def summary(self) -> dict:
        """The runs, each with the index of the run it was made from (``parent``, or
        ``None``) when that run is in this session too."""
        with self._runs_lock:
            runs = list(self.runs)
        index = {str(r.path): i for i, r in enumerate(runs)}
        items = [{"index": i, "name": r.path.name, "parent": index.get(derived.parent(r.path))}
                 for i, r in enumerate(runs)]
        return {"runs": items, "current": len(items) - 1}

    def derive(self, k: int, make, argument) -> dict:
        """Run ``make(run, argument, on_folder=...)`` (a refine or an edit; the caller holds
        :attr:`busy`) on run ``k`` and register the new folder."""

        def started(folder: Path) -> None:
            self.in_flight = folder

        try:
            new = make(self.run(k), argument, on_folder=started)
        finally:
            self.in_flight = None
        index = self.add(new)
        return {"index": index, "name": new.path.name, "parent": k, "info": new.info()}

    def abandon(self) -> Path | None:
        """Remove the folder of a refine or edit cut short by shutdown; return it."""
        folder = self.in_flight
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
        return folder


def host_allowed(host: str | None) -> bool:
    """Whether a ``Host`` (or ``Origin`` netloc) names this machine: localhost names only."""
    if not host:
        return False
    host = host.strip().lower()
    if host.startswith("["):  # [::1]:port
        name = host[1:host.find("]")] if "]" in host else ""
    else:
        name = host.rsplit(":", 1)[0] if host.count(":") == 1 else host
    return name in LOCAL_HOSTS


class Handler(BaseHTTPRequestHandler):
    server_version = "lightsq-view"
    sys_version = ""
    protocol_version = "HTTP/1.1"
    timeout = IDLE_TIMEOUT_S  # socket timeout: an idle connection ends its thread
    viewer: Viewer  # set on the subclass made by make_server

    # -- plumbing ------------------------------------------------------------------
    def log_message(self, fmt, *args):  # noqa: D102 - route access logs to logging
        log.debug("%s %s", self.address_string(), fmt % args)

    def _send(self, status: int, body: bytes, ctype: str, extra: dict | None = None, head: bool = False):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Content-Security-Policy", self.viewer.csp)
        for key, value in (extra or {}).items():
            self.send_header(key, value)
        if self.command not in ("GET", "HEAD"):
            # A refused request may leave its body unread: never reuse that connection.
            self.send_header("Connection", "close")
            self.close_connection = True
        self.end_headers()
        if not head:
            self.wfile.write(body)

    def _json(self, status: int, obj, extra=None, head=False):
        self._send(status, json.dumps(obj).encode("utf-8"), "application/json", extra, head)

    def _error(self, status: int, message: str, extra=None, head=False):
        if self.path.startswith("/api/"):
            self._json(status, {"error": message, "status": status}, extra, head)
        else:
            self._send(status, (message + "\n").encode("utf-8"), "text/plain; charset=utf-8", extra, head)

    def _file(self, path: Path, head: bool = False):
        try:
            body = path.read_bytes()
        except OSError:
            return self._error(404, "not found", head=head)
        self._send(200, body, _TYPES.get(path.suffix.lower(), "application/octet-stream"), head=head)

    def _route_path(self) -> str | None:
        """The request's decoded path, or ``None`` when it can only be a traversal attempt."""
        raw = urlsplit(self.path).path
        # Encoded slashes, backslashes, NULs and double encoding never name a file here.
        if re.search(r"%(2f|5c|00|25)", raw, re.I):
            return None
        path = unquote(raw)
        if not path.startswith("/") or path.startswith("//") or "\\" in path or "\x00" in path:
            return None
        if any(seg in ("..", ".") for seg in path.split("/")[1:]):
            return None
        return path

    def _guard(self) -> str | None:
        """Host check and path normalisation shared by every method; answers on refusal."""
        if not host_allowed(self.headers.get("Host")):
            self._error(403, f"Host {self.headers.get('Host')!r} is not allowed: lightsq view answers "
                             "only to localhost (DNS-rebinding guard)")
            return None
        path = self._route_path()
        if path is None:
            self._error(404, "not found")
        return path

    # -- methods -------------------------------------------------------------------
    def do_HEAD(self):  # noqa: N802 - http.server's naming
        self.do_GET(head=True)

    def do_GET(self, head: bool = False):  # noqa: N802
        path = self._guard()
        if path is None:
            return
        v = self.viewer
        if path in ("/", "/index.html"):
            return self._file(v.static["index.html"], head)
        if path.startswith("/static/"):
            target = v.static.get(path[len("/static/"):])
            return self._file(target, head) if target else self._error(404, "not found", head=head)
        if path == "/api/runs":
            return self._json(200, v.summary(), head=head)
        m = _RUN_API.match(path)
        if m and m.group(2):
            return self._error(405, f"{m.group(2)} accepts POST only, with a JSON body {EXPECT[m.group(2)]}",
                               {"Allow": "POST"}, head)
        if m:
            run = v.run(int(m.group(1)))
            if run is None:
                return self._error(404, f"no run {m.group(1)} in this session", head=head)
            return self._json(200, {"index": int(m.group(1)), **run.info()}, head=head)
        m = _RUN_FILE.match(path)
        if m:
            run = v.run(int(m.group(1)))
            target = run.files().get(m.group(2)) if run else None
            return self._file(target, head) if target else self._error(404, "not found", head=head)
        return self._error(404, "not found", head=head)

    def do_POST(self):  # noqa: N802
        path = self._guard()
        if path is None:
            return
        m = _RUN_API.match(path)
        if not (m and m.group(2)):
            return self._error(405, "only /api/runs/<k>/refine and /api/runs/<k>/edit accept POST",
                               {"Allow": "GET, HEAD"})
        action = m.group(2)
        origin = self.headers.get("Origin")
        if origin is not None and not host_allowed(urlsplit(origin).netloc):
            return self._error(403, f"Origin {origin!r} is not allowed: {action} is only for this page")
        run = self.viewer.run(int(m.group(1)))
        if run is None:
            return self._error(404, f"no run {m.group(1)} in this session")
        if action == "refine":
            argument, problem = self._read_id(run)
        else:
            argument, problem = self._read_primitives()
        if problem:
            return self._error(400, problem)
        if action == "refine":
            available, reason = run.multiscale()
            if not available:
                return self._error(501, reason)
        if not self.viewer.busy.acquire(blocking=False):
            return self._error(409, "a refine or edit is already running; wait for it to finish and try again")
        make = self.viewer.refine_fn if action == "refine" else self.viewer.edit_fn
        try:
            result = self.viewer.derive(int(m.group(1)), make, argument)
        except RunError as err:
            result = err
        finally:
            # Before answering: a client that sends its next request on the answer finds
            # the lock free.
            self.viewer.busy.release()
        if isinstance(result, RunError):
            return self._error(result.status, str(result))
        return self._json(200, result)

    def _read_id(self, run: RunFolder) -> tuple[int | None, str | None]:
        """The primitive id of a refine body, or why the body is refused."""
        data, problem = read_json(self.headers, self.rfile, "refine", MAX_BODY, MAX_DEPTH)
        if problem:
            return None, problem
        pid = data.get("id") if isinstance(data, dict) else None
        if isinstance(pid, bool) or not isinstance(pid, int):
            return None, f"refine expects a JSON body {EXPECT['refine']}: 'id' must be an integer, got {json.dumps(pid)}"
        ids = [p.id for p in run.abstraction().primitives]
        if pid not in ids:
            return None, (f"primitive {pid} does not exist in run {run.path.name} "
                          f"(its ids: {', '.join(map(str, ids)) or 'none'})")
        return pid, None

    def _read_primitives(self) -> tuple[list | None, str | None]:
        """The primitive records of an edit body (validated by the edit), or why the body
        is refused."""
        data, problem = read_json(self.headers, self.rfile, "edit", MAX_EDIT_BODY, MAX_EDIT_DEPTH)
        if problem:
            return None, problem
        if not isinstance(data, dict) or set(data) != {"primitives"}:
            keys = sorted(data) if isinstance(data, dict) else type(data).__name__
            return None, f"edit expects a JSON body {EXPECT['edit']}, got {keys}"
        return data["primitives"], None

    def do_PUT(self):  # noqa: N802
        self._refuse()

    do_DELETE = do_PATCH = do_OPTIONS = do_PUT  # noqa: N815

    def _refuse(self):
        if self._guard() is not None:
            self._error(405, "method not allowed", {"Allow": "GET, HEAD, POST"})


class BoundedServer(ThreadingHTTPServer):
    """A threading server with at most :data:`MAX_THREADS` connections at once, quiet
    about clients that hang up."""

    daemon_threads = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.slots = threading.BoundedSemaphore(MAX_THREADS)

    def process_request(self, request, client_address):
        if not self.slots.acquire(blocking=False):
            self.shutdown_request(request)  # over the bound: refuse the connection at once
            return
        try:
            super().process_request(request, client_address)
        except Exception:
            self.slots.release()
            raise

    def process_request_thread(self, request, client_address):
        try:
            super().process_request_thread(request, client_address)
        finally:
            self.slots.release()

    def handle_error(self, request, client_address):
        err = sys.exc_info()[1]
        if isinstance(err, (ConnectionError, TimeoutError)):
            log.debug("%s went away: %s", client_address[0], err)
        else:
            log.error("error answering %s: %s: %s", client_address[0], type(err).__name__, err)


def make_server(run_dir, port: int = 0, refine=None, edit=None) -> tuple[ThreadingHTTPServer, Viewer]:
    """A server for ``run_dir`` on 127.0.0.1:``port`` (0 picks a free port); not started.

    ``refine`` and ``edit`` replace :func:`lightsq.viewer.runs.refine` and
    :func:`lightsq.viewer.edit.edit` (tests pass fakes).
    """
    viewer = Viewer(RunFolder.open(run_dir), refine=refine, edit=edit)
    handler = type("ViewerHandler", (Handler,), {"viewer": viewer})
    return BoundedServer(("127.0.0.1", port), handler), viewer


def url(server: ThreadingHTTPServer) -> str:
    return f"http://127.0.0.1:{server.server_address[1]}/"
