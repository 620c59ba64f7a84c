"""The viewer's server: what it serves, what it refuses, and refine into a new run folder."""

from __future__ import annotations

import http.client
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from lightsq.io import load_primitives
from lightsq.viewer import runs

BIN = Path(sys.executable).parent


def request(port, method, path, body=None, headers=None, host="default"):
    """One raw request (the path is sent exactly as given); returns (status, headers, body)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    conn.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
    if host is not None:
        conn.putheader("Host", f"127.0.0.1:{port}" if host == "default" else host)
    for key, value in (headers or {}).items():
        conn.putheader(key, value)
    data = body.encode() if isinstance(body, str) else body
    if data is not None:
        conn.putheader("Content-Length", str(len(data)))
    conn.endheaders(data)
    res = conn.getresponse()
    out = res.status, dict(res.getheaders()), res.read()
    conn.close()
    return out


def refine(port, body, run=0, ctype="application/json", **kw):
    headers = {"Content-Type": ctype} if ctype else {}
    headers.update(kw.pop("headers", {}))
    status, _, raw = request(port, "POST", f"/api/runs/{run}/refine", body, headers, **kw)
    return status, json.loads(raw)


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- serving


def test_page_static_files_and_run_files_are_served(serve, small_run):
    s = serve(small_run)
    status, headers, body = request(s.port, "GET", "/")
    assert status == 200 and b"importmap" in body and headers["Content-Type"].startswith("text/html")
    assert "script-src 'self' 'sha256-" in headers["Content-Security-Policy"]
    status, headers, body = request(s.port, "GET", "/static/vendor/three/build/three.module.js")
    assert status == 200 and headers["Content-Type"].startswith("text/javascript") and b"REVISION" in body
    for name in ("primitives.json", "primitives.glb", "parts.glb", "primitives.usda", "metrics.json"):
        status, _, body = request(s.port, "GET", f"/runs/0/{name}")
        assert status == 200 and body == (small_run / name).read_bytes(), name
    status, _, body = request(s.port, "GET", "/api/runs/0")
    info = json.loads(body)
    n = len(load_primitives(small_run / "primitives.json").primitives)
    assert len(info["primitives"]) == n
    assert all(p["fit_error"] is not None and p["faces"] > 0 for p in info["primitives"])
    assert [d["name"] for d in info["downloads"] if d["present"]] == [
        "primitives.json", "primitives.glb", "parts.glb", "primitives.usda"]
    assert info["multiscale"]["available"] is False and "multiscale" in info["multiscale"]["reason"]


TRAVERSALS = [
    "/runs/0/../metrics.json",
    "/runs/0/../../../../etc/passwd",
    "/runs/0/%2e%2e/%2e%2e/etc/passwd",
    "/runs/0/%2E%2E%2Fmetrics.json",
    "/runs/0/..%2fmetrics.json",
    "/runs/0/%252e%252e%252fmetrics.json",
    "/runs/0/..\\metrics.json",
    "/runs/0/.hydra/config.yaml",
    "/runs/0/.hydra%2fconfig.yaml",
    "/runs/0//etc/passwd",
    "/static/../server.py",
    "/static/%2e%2e/server.py",
    "/static/vendor/three/../../../server.py",
    "/static//etc/passwd",
    "//etc/passwd",
    "/etc/passwd",
    "/runs/0/outside.txt",
    "/runs/7/metrics.json",
    "/runs/0/%00metrics.json",
    "http://127.0.0.1/../../etc/passwd",
]


def test_traversal_and_anything_outside_the_tables_gets_404(serve, small_run, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("secret")
    link = small_run / "outside.txt"
    link.symlink_to(secret)  # a link inside the run folder must not reach outside
    try:
        s = serve(small_run)
        for path in TRAVERSALS:
            status, _, body = request(s.port, "GET", path)
            assert status == 404, (path, status)
            assert b"secret" not in body and b"root:" not in body
    finally:
        link.unlink()


@pytest.mark.parametrize("host", ["evil.example", "evil.example:{port}", "localhost.evil.example",
                                  "127.0.0.1.nip.io:{port}", "", None])
def test_a_host_that_is_not_localhost_gets_403(serve, small_run, host):
    s = serve(small_run)
    host = host.format(port=s.port) if host else host
    for path in ("/", "/api/runs/0", "/runs/0/primitives.json"):
        status, _, body = request(s.port, "GET", path, host=host)
        assert status == 403, (host, path)
        assert b"localhost" in body
    status, _ = refine(s.port, '{"id": 0}', host=host)
    assert status == 403


@pytest.mark.parametrize("host", ["localhost:{port}", "127.0.0.1:{port}", "[::1]:{port}", "LOCALHOST"])
def test_localhost_names_are_accepted(serve, small_run, host):
    s = serve(small_run)
    assert request(s.port, "GET", "/", host=host.format(port=s.port))[0] == 200


# --------------------------------------------------------------------------- refine: refusals


def test_refine_refuses_bad_requests_with_a_clear_message(serve, multiscale_run, fake_refine):
    s = serve(multiscale_run, refine=fake_refine)
    status, headers, body = request(s.port, "GET", "/api/runs/0/refine")
    assert status == 405 and headers["Allow"] == "POST" and b"POST" in body
    cases = [
        ('{"id": 0}', "text/plain", "Content-Type"),
        ("id=0", "application/x-www-form-urlencoded", "Content-Type"),
        ("{not json", "application/json", "not valid JSON"),
        ("[0]", "application/json", "'id' must be an integer"),
        ('{"id": "0"}', "application/json", "'id' must be an integer"),
        ('{"id": true}', "application/json", "'id' must be an integer"),
        ('{"id": 1.5}', "application/json", "'id' must be an integer"),
        ('{}', "application/json", "'id' must be an integer"),
        ('{"id": 999}', "application/json", "primitive 999 does not exist"),
        ('{"id": -1}', "application/json", "primitive -1 does not exist"),
    ]
    for body, ctype, words in cases:
        status, answer = refine(s.port, body, ctype=ctype)
        assert status == 400, (body, status, answer)
        assert words in answer["error"], (body, answer)
    status, answer = refine(s.port, "x" * 5000)
    assert status == 400 and "too large" in answer["error"]
    status, answer = refine(s.port, '{"id": 0}', headers={"Origin": "http://evil.example"})
    assert status == 403 and "Origin" in answer["error"]
    status, answer = refine(s.port, '{"id": 0}', run=5)
    assert status == 404
    assert not [p for p in multiscale_run.parent.iterdir() if "_refine" in p.name]


def test_refine_without_multiscale_answers_501_and_the_page_data_says_why(serve, small_run):
    s = serve(small_run)
    status, answer = refine(s.port, '{"id": 0}')
    assert status == 501
    assert "multiscale is not available" in answer["error"] and "carve" in answer["error"]
    assert not [p for p in small_run.parent.iterdir() if "_refine" in p.name]


# --------------------------------------------------------------------------- refine: doing it


def test_refine_writes_a_new_run_folder_beside_and_never_touches_the_old(serve, multiscale_run, fake_refine):
    before = snapshot(multiscale_run)
    n = len(load_primitives(multiscale_run / "primitives.json").primitives)
    s = serve(multiscale_run, refine=fake_refine)
    status, answer = refine(s.port, '{"id": 1}')
    assert status == 200, answer
    new = multiscale_run.parent / answer["name"]
    assert answer["index"] == 1 and new.name == "ms_run_refine1" and new.is_dir()
    assert len(answer["info"]["primitives"]) == n + 1
    assert len(load_primitives(new / "primitives.json").primitives) == n + 1
    cfg = OmegaConf.load(new / ".hydra" / "config.yaml")
    assert list(cfg.stage.multiscale.targets) == [1]
    assert Path(cfg.input).is_absolute() and Path(cfg.cache.dir).is_absolute()
    assert json.loads((new / ".hydra" / "refine.json").read_text())["primitive_id"] == 1
    assert snapshot(multiscale_run) == before
    # The new run is served and listed, and can itself be refined (targets accumulate).
    assert request(s.port, "GET", "/runs/1/parts.glb")[0] == 200
    assert [r["name"] for r in json.loads(request(s.port, "GET", "/api/runs")[2])["runs"]] == [
        "ms_run", "ms_run_refine1"]
    status, again = refine(s.port, '{"id": 1}')
    assert status == 200 and again["name"] == "ms_run_refine1_2"
    # In the refined run, id 3 is the old primitive 2 (primitive 1 became ids 1 and 2).
    status, third = refine(s.port, '{"id": 3}', run=1)
    assert status == 200
    assert list(OmegaConf.load(multiscale_run.parent / third["name"] / ".hydra" / "config.yaml")
                .stage.multiscale.targets) == [1, 2]
    status, answer = refine(s.port, '{"id": 2}', run=1)
    assert status == 400 and "piece of an earlier multiscale refinement" in answer["error"]


def test_a_second_refine_while_one_runs_gets_409(serve, multiscale_run, split_job):
    release, entered = threading.Event(), threading.Event()

    def slow_job(cfg, run_dir, given=None):
        entered.set()
        assert release.wait(30)
        split_job(cfg, run_dir, given)

    s = serve(multiscale_run, refine=lambda run, pid, on_folder=None: runs.refine(run, pid, slow_job, on_folder))
    first = {}

    def first_refine():
        first["status"], first["answer"] = refine(s.port, '{"id": 0}')

    worker = threading.Thread(target=first_refine)
    worker.start()
    try:
        assert entered.wait(30)
        status, answer = refine(s.port, '{"id": 1}')
        assert status == 409 and "already running" in answer["error"]
    finally:
        release.set()
        worker.join(60)
    assert first["status"] == 200
    assert refine(s.port, '{"id": 1}')[0] == 200  # the lock is free again


def test_a_failed_refine_answers_500_and_leaves_no_folder(serve, multiscale_run):
    def broken_job(cfg, run_dir, given=None):
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "primitives.json").write_text("half")
        raise RuntimeError("stage 'multiscale' failed: boom")

    s = serve(multiscale_run, refine=lambda run, pid, on_folder=None: runs.refine(run, pid, broken_job, on_folder))
    status, answer = refine(s.port, '{"id": 0}')
    assert status == 500 and "boom" in answer["error"]
    assert not [p for p in multiscale_run.parent.iterdir() if "_refine" in p.name]


# --------------------------------------------------------------------------- the command


def test_lightsq_view_prints_its_url_serves_and_stops_on_ctrl_c(small_run):
    proc = subprocess.Popen([str(BIN / "lightsq"), "view", str(small_run)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line
        port = int(line.split("http://127.0.0.1:")[1].split("/")[0])
        assert request(port, "GET", "/api/runs")[0] == 200
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped" in out and "Traceback" not in err
    with pytest.raises(OSError):
        request(port, "GET", "/")  # the port is closed


def test_lightsq_view_on_a_folder_that_is_not_a_run_says_so(tmp_path):
    res = subprocess.run([str(BIN / "lightsq-view"), str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 1
    assert res.stderr.strip().count("\n") == 0 and "no primitives.json" in res.stderr


def test_server_binds_loopback_only(serve, small_run):
    s = serve(small_run)
    assert s.server.server_address[0] == "127.0.0.1"
    t0 = time.monotonic()
    s.close()
    assert time.monotonic() - t0 < 5
