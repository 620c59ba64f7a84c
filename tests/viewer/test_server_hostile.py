"""The viewer under hostile clients: bounded bodies, idle connections closed, a bounded
number of threads, quiet broken pipes, a checked --port."""

import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from lightsq.viewer import bodies
from lightsq.viewer import server as server_mod
from test_server import refine

BIN = Path(sys.executable).parent


@pytest.mark.parametrize("body, words", [
    ("[" * 4000 + "]" * 4000, "too large"),
    ('{"id": ' + "[" * 2000 + "]" * 2000 + "}", "nested deeper"),
    ('{"id": [[[[[1]]]]]}', "nested deeper"),
])
def test_refine_body_too_large_or_deep_is_a_400(serve, multiscale_run, body, words):
    s = serve(multiscale_run)
    status, data = refine(s.port, body)
    assert status == 400 and words in data["error"]


def test_brackets_inside_strings_do_not_count_as_nesting():
    assert bodies.nesting(b'{"id": "[[[[[[\\"[["}') == 1


def _idle(port):
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    return sock


def test_idle_connections_are_closed(serve, small_run, monkeypatch):
    monkeypatch.setattr(server_mod.Handler, "timeout", 0.3)
    s = serve(small_run)
    sock = _idle(s.port)
    start = time.monotonic()
    assert sock.recv(1) == b""  # the server hung up on the silent client
    assert time.monotonic() - start < 5
    sock.close()


def test_connections_past_the_bound_are_refused_and_threads_stay_bounded(serve, small_run, monkeypatch):
    monkeypatch.setattr(server_mod, "MAX_THREADS", 3)
    s = serve(small_run)
    before = threading.active_count()
    held = [_idle(s.port) for _ in range(3)]
    time.sleep(0.3)
    extra = [_idle(s.port) for _ in range(20)]
    for sock in extra:
        assert sock.recv(1) == b""
    assert threading.active_count() <= before + 3
    for sock in held + extra:
        sock.close()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:  # the slots come back once the clients leave
        try:
            status, _ = refine(s.port, '{"id": 0}', ctype="text/plain")
            break
        except (ConnectionError, OSError):
            time.sleep(0.1)
    assert status == 400


def test_a_client_hanging_up_is_no_traceback(serve, small_run, capsys):
    s = serve(small_run)
    try:
        raise BrokenPipeError(32, "Broken pipe")
    except BrokenPipeError:
        s.server.handle_error(None, ("127.0.0.1", 1))
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("port", ["99999", "-1", "abc"])
def test_bad_port_is_one_line(small_run, port):
    res = subprocess.run([str(BIN / "lightsq-view"), str(small_run), "--port", port],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lightsq view: error:") and port in lines[0]
