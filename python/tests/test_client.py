"""Tests of rcnav.Client against the real `rcnav serve` binary (and a stub server for retries).

Run: /usr/bin/python3 -m pytest python/tests/test_client.py -q
The binary is $RCNAV_BIN (default: build-int/server/rcnav of this checkout); the tests that need it
are skipped when it is missing. Servers run with one worker and one job thread, and every job is
tiny (reservoirs of 20-50 units, datasets of at most 2000 rows), so the suite takes seconds.
"""

from __future__ import annotations

import contextlib
import http.server
import importlib.util
import io
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple

import pytest

HERE = Path(__file__).resolve().parent
PYTHON_DIR = HERE.parent
REPO = PYTHON_DIR.parent
import importlib.util  # noqa: E402

# the package of PYTHONPATH (a build's, with the engine) when there is one, else the source tree's
if importlib.util.find_spec("rcnav") is None:
    sys.path.insert(0, str(PYTHON_DIR))

import rcnav  # noqa: E402
from rcnav import errors  # noqa: E402

try:
    import numpy as np
except ImportError:  # the client needs no numpy; the tests reading .npz files do
    np = None

needs_numpy = pytest.mark.skipif(np is None, reason="numpy is not installed")

RCNAV_BIN = os.environ.get("RCNAV_BIN", str(REPO / "build-int" / "server" / "rcnav"))
DOCS = REPO / "docs" / "python.md"
DOC_URL = "http://127.0.0.1:8080"

needs_server = pytest.mark.skipif(not os.access(RCNAV_BIN, os.X_OK),
                                  reason=f"no rcnav binary at {RCNAV_BIN} (set RCNAV_BIN)")


# ---- the real server -------------------------------------------------------------------------

class Server:
    """`rcnav serve` on a free loopback port (--port 0; it prints `port N`) with its own data dir."""

    def __init__(self, workdir: Path, *flags: str) -> None:
        workdir.mkdir(parents=True, exist_ok=True)
        self.data_dir = workdir / "data"
        self.out_path = workdir / "stdout.txt"
        self.err_path = workdir / "stderr.txt"
        self._out = open(self.out_path, "wb")
        self._err = open(self.err_path, "wb")
        cmd = [RCNAV_BIN, "serve", "--host", "127.0.0.1", "--port", "0", "--data-dir", str(self.data_dir),
               "--workers", "1", "--job-threads", "1", "--grace", "1", "--quiet",
               *flags]
        self.proc = subprocess.Popen(cmd, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + 20
        port = None
        while port is None:
            m = re.search(rb"^port (\d+)$", self.out_path.read_bytes(), re.M)
            if m:
                port = int(m.group(1))
                break
            if self.proc.poll() is not None:
                self.close()
                raise RuntimeError(f"rcnav serve exited ({self.proc.returncode}): {self.err_path.read_text()}")
            if time.monotonic() > deadline:
                self.close()
                raise RuntimeError("rcnav serve printed no port within 20 s")
            time.sleep(0.05)
        self.port = port
        self.url = f"http://127.0.0.1:{port}"

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self._out.close()
        self._err.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    if not os.access(RCNAV_BIN, os.X_OK):
        pytest.skip(f"no rcnav binary at {RCNAV_BIN} (set RCNAV_BIN)")
    s = Server(tmp_path_factory.mktemp("server"))
    yield s
    s.close()


@pytest.fixture(scope="module")
def token_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    if not os.access(RCNAV_BIN, os.X_OK):
        pytest.skip(f"no rcnav binary at {RCNAV_BIN} (set RCNAV_BIN)")
    s = Server(tmp_path_factory.mktemp("token-server"), "--token", "s3cret", "--queue", "1",
               "--max-job-seconds", "2")
    yield s
    s.close()


@pytest.fixture
def client(server: Server) -> rcnav.Client:
    return rcnav.Client(server.url, timeout=30)


def write_series(path: Path, rows: int = 600) -> Path:
    """A CSV t,u,y with u(t) = sin(0.05 t) cos(0.013 t) and y(t) = u(t+1)."""
    with open(path, "w") as f:
        f.write("t,u,y\n")
        for t in range(rows):
            u, y = (math.sin(0.05 * s) * math.cos(0.013 * s) for s in (t, t + 1))
            f.write(f"{t},{u:.6f},{y:.6f}\n")
    return path


def long_sweep(dataset: str) -> Dict[str, Any]:
    """A sweep of 2000 trials of N = 200 (about 10 s on 2 threads, 5x the 2 s time limit of
    token_server), cancelled or timed out by the tests. At N = 50 the batched sweep took 2.1 s and
    sometimes finished inside that limit."""
    return {"kind": "sweep", "dataset": dataset, "inputs": [], "outputs": ["y"],
            "reservoir": {"size": 200, "seed": 1, "feedback": True}, "washout": 50, "end": 1000,
            "readout": {"cv": None},
            "grid": {"spectral_radius": {"from": 0.5, "to": 1.2, "num": 50},
                     "leak_rate": {"from": 0.1, "to": 1.0, "num": 40}}, "seeds": 1}


def wait_state(c: rcnav.Client, job: rcnav.Job, states: Tuple[str, ...], timeout: float = 30) -> rcnav.Job:
    deadline = time.monotonic() + timeout
    while True:
        j = c.job(job)
        if j.state in states:
            return j
        assert time.monotonic() < deadline, f"job {j.id} still {j.state}"
        time.sleep(0.02)


# ---- against the real server -------------------------------------------------------------------

@needs_server
def test_health(client: rcnav.Client) -> None:
    h = client.health()
    assert h["status"] == "ok" and h["accepting"] is True
    assert re.fullmatch(r"\d+\.\d+\.\d+", h["version"])


@needs_server
@needs_numpy
def test_upload_csv_roundtrip(client: rcnav.Client, tmp_path: Path) -> None:
    csv = write_series(tmp_path / "series.csv", rows=600)
    ds = client.upload_dataset(csv, inputs=["u"], outputs=["y"], name="series-600")
    assert ds["created"] is True
    assert re.fullmatch(r"ds_[0-9a-f]{16}", ds["id"])
    meta = ds["meta"]
    assert (meta["rows"], meta["columns"], meta["inputs"], meta["outputs"], meta["name"], meta["kind"]) == \
        (600, ["t", "u", "y"], ["u"], ["y"], "series-600", "table")
    assert meta["bytes"] == csv.stat().st_size

    # the same table and roles: the same id, created False — from bytes and from a file object
    again = client.upload_dataset(csv.read_bytes(), inputs=["u"], outputs=["y"], name="series-600")
    assert (again["id"], again["created"]) == (ds["id"], False)
    with open(csv, "rb") as f:
        third = client.upload_dataset(f, inputs=["u"], outputs=["y"], name="series-600", format="csv")
    assert (third["id"], third["created"]) == (ds["id"], False)
    # other roles: another dataset
    other = client.upload_dataset(csv, inputs=["t", "u"], outputs=["y"])
    assert other["id"] != ds["id"] and other["meta"]["inputs"] == ["t", "u"]

    assert client.dataset(ds["id"])["meta"]["sha256"] == meta["sha256"]
    assert {ds["id"], other["id"]} <= {d["id"] for d in client.datasets()}

    # the stored table, downloaded and read with numpy, holds the CSV's values
    path = client.download_dataset(ds["id"], tmp_path)
    assert path == str(tmp_path / f"{ds['id']}.npz") and not os.path.exists(path + ".part")
    z = np.load(path)
    values = z["values"]
    assert values.shape == (600, 3)
    expected = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(values, expected)
    assert json.loads(bytes(z["meta"]))["columns"] == ["t", "u", "y"]

    # delete: gone (404), and a second delete is a 404 too
    assert client.delete_dataset(other["id"]) == {"id": other["id"], "deleted": True}
    with pytest.raises(rcnav.ServerError) as e:
        client.dataset(other["id"])
    assert (e.value.status, e.value.code, e.value.field) == (404, "not_found", "id")
    with pytest.raises(rcnav.RequestRejected):
        client.delete_dataset(other["id"])


@needs_server
def test_upload_errors(client: rcnav.Client, tmp_path: Path) -> None:
    with pytest.raises(rcnav.ServerError) as e:
        client.upload_dataset(b"a,b\n1,2\n3,oops\n")
    err = e.value
    assert isinstance(err, ValueError) and isinstance(err, rcnav.RequestRejected)
    assert (err.status, err.code, err.field) == (400, "invalid_argument", "body")
    assert "line 3" in err.message and "'oops' is not a number" in err.message

    csv = write_series(tmp_path / "s.csv", rows=50)
    with pytest.raises(rcnav.ServerError) as e:
        client.upload_dataset(csv, inputs=["u", "nope"])
    assert (e.value.status, e.value.code, e.value.field) == (400, "invalid_argument", "inputs[1]")
    assert "no column 'nope'" in e.value.message

    with pytest.raises(ValueError, match="comma"):
        client.upload_dataset(csv, inputs=["a,b"])
    with pytest.raises(FileNotFoundError):
        client.upload_dataset(tmp_path / "missing.csv")


@needs_server
@needs_numpy
def test_train_wait_progress_result_and_model(client: rcnav.Client, tmp_path: Path) -> None:
    task = client.task_dataset("sine", length=800, seed=1)
    assert task["meta"]["rows"] == 800 and task["meta"]["columns"] == ["y"]
    assert task["meta"]["task"]["task"] == "sine"
    # the same spec: the same dataset
    assert client.task_dataset("sine", length=800, seed=1)["id"] == task["id"]

    calls: List[Tuple[str, float]] = []
    job = client.submit({"kind": "train", "dataset": task["id"], "inputs": [], "outputs": ["y"],
                         "reservoir": {"size": 30, "seed": 1, "feedback": True},
                         "readout": {"cv": None, "ridge": {"lambda": 1e-6}}, "washout": 50, "end": 600})
    assert job.kind == "train" and job.state in ("queued", "running", "succeeded")
    assert job.data["request"]["reservoir"]["size"] == 30

    done = client.wait(job, poll=0.02, progress=lambda stage, fraction: calls.append((stage, fraction)))
    assert done.succeeded and done.state == "succeeded" and done.error is None
    assert calls and calls[-1] == ("done", 1.0)
    assert all(a != b for a, b in zip(calls, calls[1:])), "progress is reported only when it changes"
    assert [f for _, f in calls] == sorted(f for _, f in calls)
    m = done.metrics
    assert m is not None
    assert (m["reservoir_size"], m["lambda"], m["cross_validated"], m["samples"]) == (30, 1e-6, False, 549)
    assert m["train_nmse"] < 1e-4

    result = client.result(done)
    assert result["kind"] == "train" and result["metrics"] == m
    assert result["job"]["id"] == done.id
    assert done.id in {j.id for j in client.jobs(state="succeeded")}
    assert all(j.state == "succeeded" for j in client.jobs(state="succeeded"))
    assert len(client.jobs(limit=1)) == 1

    # a teacher-forced evaluate on the held-out rows predicts the sine closely
    ev = client.wait(client.submit(kind="evaluate", model=m["model"], dataset=task["id"], begin=600,
                                   warmup=50), poll=0.02)
    assert ev.metrics["samples"] == 149 and ev.metrics["mode"] == "teacher_forced"
    assert ev.metrics["nmse"] < 1e-3
    arrays = client.result(ev)["arrays"]
    assert len(arrays["predicted"]["y"]) == len(arrays["desired"]["y"]) == 149

    # the model: its record and its .npz opened with numpy
    model = client.model(m["model"])
    assert model["job_id"] == done.id and model["meta"]["reservoir"]["size"] == 30
    assert m["model"] in {x["id"] for x in client.models()}
    path = client.download_model(m["model"], tmp_path / "model.npz")
    assert path == str(tmp_path / "model.npz")
    z = np.load(path)
    assert sorted(z.files) == ["bias", "meta", "w_fb", "w_in", "w_out", "w_res_data", "w_res_indices",
                               "w_res_indptr"]
    meta = json.loads(bytes(z["meta"]))
    assert meta["format"] == "rcnav.model.npz" and meta["id"] == m["model"]
    assert meta["stored"]["output_columns"] == ["y"]
    assert z["w_out"].shape == (1, 31)          # 30 states + the bias (no inputs)
    assert z["w_res_indptr"].shape == (31,) and z["w_fb"].shape == (30, 1)
    assert z["w_res_indptr"][-1] == z["w_res_data"].size == z["w_res_indices"].size > 0


@needs_server
def test_small_sweep_result_and_partial(client: rcnav.Client) -> None:
    ds = client.task_dataset("sine", length=700, seed=2)
    job = client.submit({"kind": "sweep", "dataset": ds["id"], "inputs": [], "outputs": ["y"],
                         "reservoir": {"size": 20, "seed": 1, "feedback": True}, "washout": 50, "end": 500,
                         "readout": {"cv": None, "ridge": {"lambda": 1e-6}},
                         "grid": {"spectral_radius": [0.8, 1.0], "leak_rate": [0.5, 1.0]}, "seeds": 2})
    done = client.wait(job, poll=0.02)
    assert done.metrics["trials"] == 4 * 2 and done.metrics["points"] == 4
    assert done.metrics["parameters"] == ["leak_rate", "spectral_radius"]
    res = client.result(done)
    board = res["leaderboard"]
    assert [r["rank"] for r in board] == [1, 2, 3, 4]
    means = [r["metrics"]["one_step_nmse"]["mean"] for r in board]
    assert means == sorted(means)
    assert all(r["metrics"]["one_step_nmse"]["n"] == 2 for r in board)
    assert {(r["params"]["leak_rate"], r["params"]["spectral_radius"]) for r in board} == \
        {(0.5, 0.8), (0.5, 1.0), (1.0, 0.8), (1.0, 1.0)}
    best = done.metrics["best"]
    assert best["params"] == board[0]["params"] and client.model(best["model"])["id"] == best["model"]
    assert client.partial(done) is None            # finished: no partial result (a 404 the client maps)


@needs_server
def test_cancel_partial_timeout(client: rcnav.Client) -> None:
    ds = client.task_dataset("sine", length=1200, seed=3)
    a = client.submit(long_sweep(ds["id"]))
    b = client.submit(long_sweep(ds["id"]))          # queued behind a (one worker)
    assert b.state == "queued"

    # cancelling a queued job: cancelled at once
    cb = client.cancel(b)
    assert cb.state == "cancelled" and cb.data["cancel_requested"] is True
    with pytest.raises(rcnav.JobCancelled) as e:
        client.wait(b)
    assert e.value.job.state == "cancelled"

    # a wait that times out leaves the job running
    with pytest.raises(rcnav.WaitTimeout) as t:
        client.wait(a, poll=0.05, timeout=0.3)
    assert isinstance(t.value, TimeoutError) and t.value.job.state in ("queued", "running")

    # the running sweep's leaderboard so far
    deadline = time.monotonic() + 60
    part = client.partial(a)
    while part is None:
        assert time.monotonic() < deadline, "no partial leaderboard within 60 s"
        time.sleep(0.05)
        part = client.partial(a)
    assert part["partial"] is True and part["trials"] == 2000
    assert 0 < part["trials_done"] < 2000
    assert len(part["leaderboard"]) == part["trials_done"]     # one seed: one point per trial
    with pytest.raises(rcnav.ServerError) as e:
        client.result(a)
    assert (e.value.status, e.value.code) == (409, "not_ready")

    ca = client.cancel(a)
    assert ca.state in ("running", "cancelled") and ca.data["cancel_requested"] is True
    with pytest.raises(rcnav.JobCancelled) as e:
        client.wait(a, poll=0.05, timeout=60)
    assert e.value.job.id == a.id and e.value.job.state == "cancelled"
    assert not isinstance(e.value, rcnav.JobFailed)

    with pytest.raises(rcnav.ServerError) as e:
        client.result(a)
    assert (e.value.status, e.value.code) == (410, "not_ready")
    with pytest.raises(rcnav.ServerError) as e:
        client.cancel(a)
    assert (e.value.status, e.value.code, e.value.field) == (409, "conflict", "id")
    assert client.partial(a) is None
    with pytest.raises(rcnav.ServerError) as e:
        client.partial("job_0000000000000000")    # an unknown job is still an error
    assert (e.value.status, e.value.code) == (404, "not_found")


@needs_server
def test_error_mapping(client: rcnav.Client) -> None:
    ds = client.task_dataset("sine", length=300, seed=4)
    with pytest.raises(rcnav.ServerError) as e:
        client.submit({"kind": "train", "dataset": ds["id"], "reservoir": {"sise": 3}})
    err = e.value
    assert type(err) is rcnav.RequestRejected and isinstance(err, ValueError)
    assert not isinstance(err, RuntimeError)
    assert (err.status, err.code, err.field, err.message) == (400, "invalid_argument", "reservoir.sise",
                                                              "unknown field")
    assert err.method == "POST" and err.url.endswith("/v1/jobs")
    assert str(err).startswith("HTTP 400 invalid_argument on field 'reservoir.sise': unknown field")

    with pytest.raises(rcnav.ServerError) as e:
        client.submit(kind="train")
    assert (e.value.status, e.value.field, e.value.message) == (400, "dataset", "is required")

    with pytest.raises(rcnav.ServerError) as e:
        client.submit(kind="train", dataset="ds_00000000000000ff")
    assert (e.value.status, e.value.code) == (404, "not_found")

    with pytest.raises(rcnav.ServerError) as e:
        client.submit(kind="train", dataset=ds["id"], reservoir={"size": 100000})
    assert (e.value.status, e.value.code, e.value.field) == (422, "limit_exceeded", "reservoir.size")

    with pytest.raises(rcnav.ServerError) as e:
        client.job("job_0000000000000000")
    assert (e.value.status, e.value.code, e.value.field) == (404, "not_found", "id")

    with pytest.raises(rcnav.ServerError) as e:
        client.jobs(limit=500)
    assert (e.value.status, e.value.field) == (400, "limit")

    with pytest.raises(TypeError):
        client.job(None)  # type: ignore[arg-type]


@needs_server
def test_token_queue_full_and_failed_job(token_server: Server) -> None:
    url = token_server.url
    assert rcnav.Client(url).health()["status"] == "ok"          # /healthz needs no token
    for c in (rcnav.Client(url), rcnav.Client(url, token="wrong")):
        with pytest.raises(rcnav.ServerError) as e:
            c.jobs()
        assert (e.value.status, e.value.code) == (401, "unauthorized")
        assert isinstance(e.value, ValueError)

    c = rcnav.Client(url, token="s3cret", retries=0)
    assert c.jobs() == []
    ds = c.task_dataset("sine", length=1200, seed=5)

    # --queue 1: one running, one queued, the next is refused with 429 and Retry-After
    a = c.submit(long_sweep(ds["id"]))
    wait_state(c, a, ("running", "failed", "succeeded"))
    b = c.submit(long_sweep(ds["id"]))
    with pytest.raises(rcnav.ServerError) as e:
        c.submit(long_sweep(ds["id"]))
    assert (e.value.status, e.value.code, e.value.retry_after) == (429, "queue_full", 5.0)
    assert isinstance(e.value, rcnav.RequestRejected)
    assert c.cancel(b).state == "cancelled"

    # --max-job-seconds 2: the long sweep fails with time_limit
    with pytest.raises(rcnav.JobFailed) as f:
        c.wait(a, poll=0.1, timeout=60)
    jf = f.value
    assert isinstance(jf, RuntimeError) and jf.code == "time_limit"
    assert jf.job.state == "failed" and jf.job.error["code"] == "time_limit"
    assert jf.message and "time_limit" in str(jf)


def test_connection_refused() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"http://127.0.0.1:{port}"
    with pytest.raises(rcnav.ConnectionFailed) as e:
        rcnav.Client(url, timeout=5).health()
    assert isinstance(e.value, ConnectionError) and not isinstance(e.value, rcnav.ServerError)
    assert url in str(e.value) and e.value.url == url


def test_bad_url() -> None:
    with pytest.raises(ValueError):
        rcnav.Client("ftp://example.org")


def test_engine_names_without_the_extension() -> None:
    if importlib.util.find_spec("rcnav._rcnav") is not None:
        pytest.skip("the engine extension is built: rcnav.ESN resolves")
    with pytest.raises(ImportError, match=r"not built.*docs/python\.md"):
        rcnav.ESN  # noqa: B018
    with pytest.raises(ImportError, match="not built"):
        from rcnav import sweep  # noqa: F401
    with pytest.raises(AttributeError):
        rcnav.no_such_name  # noqa: B018
    assert {"Client", "ESN", "ServerError"} <= set(dir(rcnav))


def test_exception_hierarchy() -> None:
    assert issubclass(rcnav.ServerError, rcnav.RcnavError)
    assert issubclass(rcnav.ConfigError, ValueError) and issubclass(rcnav.ConfigError, rcnav.RcnavError)
    e4 = errors.ServerError.from_response(404, {"error": {"code": "not_found", "message": "m", "field": "id"}})
    e5 = errors.ServerError.from_response(503, "<html>down</html>", retry_after=2.0)
    assert type(e4) is errors.RequestRejected and isinstance(e4, ValueError)
    assert type(e5) is errors.ServerFailure and isinstance(e5, RuntimeError)
    assert (e5.code, e5.message, e5.retry_after) == ("", "<html>down</html>", 2.0)
    import pickle
    back = pickle.loads(pickle.dumps(e4))
    assert (type(back), back.status, back.code, back.field) == (errors.RequestRejected, 404, "not_found", "id")


# ---- retries, against a stub server ------------------------------------------------------------

class _Stub(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, script: List[Tuple[int, Dict[str, str], Any]]) -> None:
        super().__init__(("127.0.0.1", 0), _StubHandler)
        self.script = list(script)           # (status, headers, body) per request; the last repeats
        self.requests: List[Tuple[str, str, Dict[str, str], bytes]] = []


class _StubHandler(http.server.BaseHTTPRequestHandler):
    server: _Stub
    protocol_version = "HTTP/1.1"

    def log_message(self, *args: Any) -> None:
        pass

    def _body(self) -> bytes:
        if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
            out = b""
            while True:
                size = int(self.rfile.readline().strip(), 16)
                if size == 0:
                    self.rfile.readline()
                    return out
                out += self.rfile.read(size)
                self.rfile.readline()
        return self.rfile.read(int(self.headers.get("Content-Length", "0")))

    def _serve(self) -> None:
        body = self._body()
        self.server.requests.append((self.command, self.path, dict(self.headers), body))
        status, headers, payload = self.server.script.pop(0) if len(self.server.script) > 1 else self.server.script[0]
        data = json.dumps(payload).encode()
        self.send_response(status)
        for k, v in headers.items():
            self.send_header(k, v)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    do_GET = do_POST = do_DELETE = _serve


@contextlib.contextmanager
def stub(script: List[Tuple[int, Dict[str, str], Any]]) -> Iterator[_Stub]:
    s = _Stub(script)
    t = threading.Thread(target=s.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    t.start()
    try:
        yield s
    finally:
        s.shutdown()
        s.server_close()


JOB = {"id": "job_1", "kind": "simulate", "state": "queued", "progress": {"stage": "", "fraction": 0.0},
       "metrics": None, "error": None}
FULL = {"error": {"code": "queue_full", "message": "the queue is full", "field": ""}}
DOWN = {"error": {"code": "unavailable", "message": "shutting down", "field": ""}}


def test_retry_429_then_accepted() -> None:
    with stub([(429, {"Retry-After": "0"}, FULL), (429, {"Retry-After": "0"}, FULL), (202, {}, JOB)]) as s:
        job = rcnav.Client(f"http://127.0.0.1:{s.server_port}", token="t").submit(kind="simulate")
        assert job.id == "job_1" and job.state == "queued"
        assert len(s.requests) == 3
        method, path, headers, body = s.requests[-1]
        assert (method, path, headers["Authorization"]) == ("POST", "/v1/jobs", "Bearer t")
        assert json.loads(body) == {"kind": "simulate"}


def test_retry_bounded_then_raises() -> None:
    with stub([(429, {"Retry-After": "0"}, FULL)]) as s:
        c = rcnav.Client(f"http://127.0.0.1:{s.server_port}", retries=2)
        with pytest.raises(rcnav.ServerError) as e:
            c.submit(kind="simulate")
        assert (e.value.status, e.value.code, e.value.retry_after) == (429, "queue_full", 0.0)
        assert len(s.requests) == 3                 # the first and two retries
    with stub([(503, {}, DOWN)]) as s:             # no Retry-After: no retry
        with pytest.raises(rcnav.ServerFailure) as e:
            rcnav.Client(f"http://127.0.0.1:{s.server_port}").health()
        assert isinstance(e.value, RuntimeError) and e.value.retry_after is None
        assert len(s.requests) == 1


def test_retry_after_is_honoured_and_capped() -> None:
    with stub([(503, {"Retry-After": "1"}, DOWN), (200, {}, {"status": "ok"})]) as s:
        t0 = time.monotonic()
        assert rcnav.Client(f"http://127.0.0.1:{s.server_port}").health() == {"status": "ok"}
        assert time.monotonic() - t0 >= 0.95
    with stub([(429, {"Retry-After": "120"}, FULL), (202, {}, JOB)]) as s:
        t0 = time.monotonic()
        rcnav.Client(f"http://127.0.0.1:{s.server_port}", max_retry_wait=0.1).submit(kind="simulate")
        assert time.monotonic() - t0 < 5 and len(s.requests) == 2


def _job(state: str, stage: str, fraction: float, error: Optional[Dict[str, str]] = None) -> Dict[str, Any]:
    return dict(JOB, state=state, progress={"stage": stage, "fraction": fraction}, error=error)


def test_wait_reports_each_change_once() -> None:
    script = [(200, {}, _job("queued", "", 0.0)), (200, {}, _job("running", "build", 0.1)),
              (200, {}, _job("running", "build", 0.1)), (200, {}, _job("running", "build", 0.1)),
              (200, {}, _job("running", "store", 0.9)), (200, {}, _job("succeeded", "done", 1.0))]
    with stub(script) as s:
        calls: List[Tuple[str, float]] = []
        job = rcnav.Client(f"http://127.0.0.1:{s.server_port}").wait(
            "job_1", poll=0, progress=lambda stage, fraction: calls.append((stage, fraction)))
        assert calls == [("", 0.0), ("build", 0.1), ("store", 0.9), ("done", 1.0)]
        assert len(s.requests) == 6 and all(r[1] == "/v1/jobs/job_1" for r in s.requests)
        assert job.state == "succeeded" and job.progress == rcnav.Progress("done", 1.0)


def test_url_path_prefix_and_quoting() -> None:
    with stub([(200, {}, JOB)]) as s:
        c = rcnav.Client(f"127.0.0.1:{s.server_port}/rcnav/")      # no scheme: http
        assert c.url == f"http://127.0.0.1:{s.server_port}/rcnav"
        c.job("job_1")
        c.jobs(state="running", limit=5)
        c.model("a/b")
        assert [r[1] for r in s.requests] == ["/rcnav/v1/jobs/job_1", "/rcnav/v1/jobs?limit=5&offset=0&state=running",
                                              "/rcnav/v1/models/a%2Fb"]
        assert "Authorization" not in s.requests[0][2]


def test_wait_raises_job_failed_with_its_error() -> None:
    error = {"code": "storage_full", "message": "no space left", "field": "dataset"}
    with stub([(200, {}, _job("running", "run", 0.5)), (200, {}, _job("failed", "failed", 0.5, error))]) as s:
        with pytest.raises(rcnav.JobFailed) as e:
            rcnav.Client(f"http://127.0.0.1:{s.server_port}").wait("job_1", poll=0)
        assert (e.value.code, e.value.message, e.value.field) == ("storage_full", "no space left", "dataset")
        assert e.value.job.error == error and isinstance(e.value, rcnav.JobError)
        assert str(e.value) == "job job_1 (simulate) failed: storage_full on field 'dataset': no space left"


def test_upload_retry_resends_the_file(tmp_path: Path) -> None:
    csv = write_series(tmp_path / "s.csv", rows=300)
    content = csv.read_bytes()
    created = {"id": "ds_1", "created": True}
    for source in (csv, open(csv, "rb")):
        with stub([(503, {"Retry-After": "0"}, DOWN), (201, {}, created)]) as s:
            got = rcnav.Client(f"http://127.0.0.1:{s.server_port}").upload_dataset(
                source, inputs=["u"], outputs=["y"], name="n")
            assert got == created and len(s.requests) == 2
            for method, path, headers, body in s.requests:
                assert method == "POST" and path == "/v1/datasets?inputs=u&outputs=y&name=n"
                assert headers["Content-Type"] == "text/csv"          # the name ends in .csv
                assert headers["Content-Length"] == str(len(content)) and body == content
        if not isinstance(source, Path):
            source.close()

    class Stream(io.RawIOBase):  # not seekable, no length: sent chunked, never retried
        def __init__(self) -> None:
            self._f = io.BytesIO(content)

        def readable(self) -> bool:
            return True

        def readinto(self, b: Any) -> int:
            data = self._f.read(len(b))
            b[:len(data)] = data
            return len(data)

    with stub([(201, {}, created)]) as s:
        rcnav.Client(f"http://127.0.0.1:{s.server_port}").upload_dataset(Stream(), format="csv")
        _, path, headers, body = s.requests[0]
        assert path == "/v1/datasets?format=csv" and body == content
        assert headers.get("Transfer-Encoding") == "chunked"
    with stub([(503, {"Retry-After": "0"}, DOWN), (201, {}, created)]) as s:
        with pytest.raises(rcnav.ServerFailure):
            rcnav.Client(f"http://127.0.0.1:{s.server_port}").upload_dataset(Stream())
        assert len(s.requests) == 1


# ---- the docs: the python blocks of docs/python.md's client section, run as one script --------

def doc_blocks() -> List[str]:
    text = DOCS.read_text()
    start = text.index("## The REST client (rcnav.Client)")
    end = text.find("\n## ", start + 1)
    section = text[start:] if end < 0 else text[start:end]
    return re.findall(r"^```python\n(.*?)^```", section, re.S | re.M)


# lines the example prints: each must be in the docs (as its comment) and in the run's output
DOC_OUTPUT = [
    "ok",
    "ds_abff543d2048632d True 2000 ['t', 'u', 'y']",
    "succeeded 1e-08 1199",
    "399 True",
    "(399,)",
    "['bias', 'meta', 'w_fb', 'w_in', 'w_out', 'w_res_data', 'w_res_indices', 'w_res_indptr']",
    "['y'] (1, 52)",
    "ds_25d09ae66f631035 ['x'] 2000",
    "1 {'leak_rate': 0.3, 'spectral_radius': 1.1} 0.0727",
    "2 {'leak_rate': 0.65, 'spectral_radius': 0.8} 0.1388",
    "3 {'leak_rate': 0.3, 'spectral_radius': 0.8} 0.2389",
    "400 invalid_argument reservoir.sise unknown field",
    "HTTP 400 invalid_argument on field 'reservoir.sise': unknown field (POST http://127.0.0.1:8080/v1/jobs)",
]


@needs_server
@needs_numpy
def test_docs_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           capsys: pytest.CaptureFixture[str]) -> None:
    blocks = doc_blocks()
    assert len(blocks) >= 7, "the client section of docs/python.md lost its python blocks"
    assert DOC_URL in blocks[0]
    docs = DOCS.read_text()
    for line in DOC_OUTPUT:
        assert line in docs, f"docs/python.md no longer shows {line!r}"

    s = Server(tmp_path / "server")       # a fresh server: the first upload is `created: True`
    try:
        monkeypatch.chdir(tmp_path)
        ns: Dict[str, Any] = {"__name__": "docs_example"}
        code = "\n".join(blocks).replace(DOC_URL, s.url)
        exec(compile(code, str(DOCS), "exec"), ns)
        out = capsys.readouterr().out
        printed = [line.strip() for line in out.splitlines()]
        for line in DOC_OUTPUT:
            assert line.replace(DOC_URL, s.url) in printed, f"the example did not print {line!r}:\n{out}"
        assert ns["job"].state == "succeeded" and ns["sweep"].state == "succeeded"
        assert ns["best"]["params"] == {"leak_rate": 0.3, "spectral_radius": 1.1}
        assert len(ns["leaderboard"]) == 6
        assert (tmp_path / "model.npz").is_file() and ns["m"]["w_out"].shape == (1, 52)
        assert rcnav.Client(s.url).job(ns["big"]).state == "cancelled"
        assert any(re.fullmatch(r"job job_[0-9a-f]+ \(sweep\) was cancelled", p) for p in printed)
    finally:
        s.close()
