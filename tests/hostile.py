#!/usr/bin/python3
"""The job service against hostile clients and unlucky operators (issue 11).

Starts the real `rcnav serve` on loopback port 0 (several times, with different flags) and
checks, case by case: nothing a client sends crashes the server or gets a 5xx (invalid UTF-8 in
paths, bodies, ids and queries; numbers like 1e400; duplicate keys; huge and chunked bodies;
bodies without a length; foreign Hosts and Origins), slow clients do not starve the others, a
job over --max-job-seconds fails with code time_limit, a full disk fails the job with code
storage_full and the service recovers when space returns, a second server on the same port or
data directory exits with a clear error, a second SIGTERM does not kill the server, and jobs
interrupted by kill -9 are retried at most --max-attempts times with their orphan files removed.

Every request loop is bounded; traffic goes to 127.0.0.1 only. The full-disk case mounts a small
tmpfs and needs root (CI runs as root); without it, that case is reported as skipped.

    tests/hostile.py [path/to/rcnav]      (default: build/server/rcnav, or $RCNAV_BIN)
    RCNAV_HOSTILE_CASES=full_disk,instances tests/hostile.py ...    (only those cases)
"""
import http.client
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("RCNAV_BIN", os.path.join(ROOT, "build/server/rcnav"))
WORK = tempfile.mkdtemp(prefix="rcnav-hostile.")
PASSED = []
FAILED = []
SKIPPED = []


def check(cond, what):
    (PASSED if cond else FAILED).append(what)
    if not cond:
        print("FAIL:", what, flush=True)
    return cond


class Server:
    """One `rcnav serve` process on a free port."""

    def __init__(self, data, *flags, expect_start=True):
        self.data = data
        self.log = open(os.path.join(WORK, "server.log"), "ab")
        self.proc = subprocess.Popen(
            [BIN, "serve", "--host", "127.0.0.1", "--port", "0", "--data-dir", data, "--workers", "1",
             "--job-threads", "2", "--grace", "2", "--max-body", "65536", "--min-free-disk", "1000000", *flags],
            stdout=subprocess.PIPE, stderr=self.log)
        self.port = None
        if expect_start:
            line = self.proc.stdout.readline().decode()
            if not line.startswith("port "):
                raise RuntimeError("the server did not start: " + self.tail())
            self.port = int(line.split()[1])

    def tail(self):
        self.log.flush()
        with open(os.path.join(WORK, "server.log"), "rb") as f:
            return f.read()[-2000:].decode(errors="replace")

    def alive(self):
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGTERM, timeout=30):
        if self.alive():
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None

    # ---- requests
    def raw(self, data, timeout=10, read=True):
        """Sends raw bytes; returns (status, headers, body) of the answer, or None when the
        connection closed without one."""
        s = socket.create_connection(("127.0.0.1", self.port), timeout=timeout)
        try:
            s.sendall(data)
            if not read:
                return s
            buf = b""
            while True:
                try:
                    chunk = s.recv(65536)
                except socket.timeout:
                    break
                if not chunk:
                    break
                buf += chunk
                if b"\r\n\r\n" in buf:
                    head, _, rest = buf.partition(b"\r\n\r\n")
                    length = [int(h.split(b":")[1]) for h in head.split(b"\r\n") if h.lower().startswith(b"content-length:")]
                    if length and len(rest) >= length[0]:
                        break
            s.close()
            if not buf:
                return None
            head, _, body = buf.partition(b"\r\n\r\n")
            lines = head.split(b"\r\n")
            status = int(lines[0].split()[1])
            headers = {}
            for h in lines[1:]:
                k, _, v = h.partition(b":")
                headers[k.decode().strip().lower()] = v.decode(errors="replace").strip()
            return status, headers, body
        except OSError:
            s.close()
            return None

    def request(self, method, path, body=None, headers=None, timeout=10):
        """(status, parsed JSON or raw bytes, headers); path is sent as given (bytes allowed)."""
        h = {"Host": "127.0.0.1:%d" % self.port, "Connection": "close"}
        if body is not None:
            if isinstance(body, (dict, list)):
                body = json.dumps(body).encode()
            elif isinstance(body, str):
                body = body.encode()
            h["Content-Type"] = "application/json"
            h["Content-Length"] = str(len(body))
        h.update(headers or {})
        if isinstance(path, str):
            path = path.encode()
        req = method.encode() + b" " + path + b" HTTP/1.1\r\n"
        for k, v in h.items():
            if v is None:
                continue
            req += k.encode() + b": " + (v if isinstance(v, bytes) else str(v).encode()) + b"\r\n"
        req += b"\r\n" + (body or b"")
        r = self.raw(req, timeout=timeout)
        if r is None:
            return None, None, {}
        status, hdrs, raw = r
        try:
            return status, json.loads(raw.decode("utf-8")), hdrs
        except (ValueError, UnicodeDecodeError):
            return status, raw, hdrs

    def job(self, body):
        st, j, _ = self.request("POST", "/v1/jobs", body)
        if st != 202:
            raise RuntimeError("submit -> %s %s" % (st, j))
        return j["id"]

    def wait_job(self, jid, states=("succeeded", "failed", "cancelled"), timeout=60):
        t0 = time.time()
        while time.time() - t0 < timeout:
            st, j, _ = self.request("GET", "/v1/jobs/" + jid)
            if st == 200 and j["state"] in states:
                return j
            time.sleep(0.1)
        return None


def is_error(j, code=None, field=None):
    if not isinstance(j, dict) or set(j.get("error", {})) != {"code", "message", "field"}:
        return False
    e = j["error"]
    return (code is None or e["code"] == code) and (field is None or e["field"] == field)


def expect_error(srv, status, code, field, method, path, body=None, headers=None, what=None):
    st, j, _ = srv.request(method, path, body, headers)
    ok = st == status and is_error(j, code, field)
    check(ok, "%s -> %s %s|%s (got %s %s)" % (what or (method + " " + repr(path)), status, code, field, st,
                                             str(j)[:200]))
    return j


# ---------------------------------------------------------------------------------------------
def case_bad_input():
    data = os.path.join(WORK, "bad")
    for flags in ((), ("--token", "t0k")):
        srv = Server(data, *flags)
        auth = {"Authorization": "Bearer t0k"} if flags else {}
        tag = " (token)" if flags else ""
        # 1. invalid UTF-8 in paths, on every method and on known and unknown routes
        for method in ("GET", "POST", "PUT", "DELETE", "PATCH"):
            for path in ("/x%ff", "/v1/jobs/%ff", "/v1/jobs/%ff/result", "/v1/%ff", "/v1/datasets/%c3%28",
                         "/v1/models/%ed%a0%80", "/%ff%fe/%00"):
                body = {} if method in ("POST", "PUT", "PATCH") else None
                st, j, _ = srv.request(method, path, body, auth)
                check(st is not None and 400 <= st < 500 and is_error(j),
                      "%s %s%s -> a 4xx JSON error (got %s %s)" % (method, path, tag, st, str(j)[:120]))
        check(srv.alive(), "the server survives invalid UTF-8 paths" + tag)
        if flags:
            srv.stop()
            continue
        # 2. invalid UTF-8 in bodies, ids and query strings; numbers out of range
        expect_error(srv, 400, "invalid_argument", "body", "POST", "/v1/jobs",
                     b'{"kind": "simulate", "environment": "\xff"}', what="invalid UTF-8 in a body string")
        expect_error(srv, 400, "invalid_argument", "body", "POST", "/v1/jobs",
                     b'{"kind": "simulate", "\xc3\x28": 1}', what="invalid UTF-8 in a body key")
        expect_error(srv, 400, "invalid_argument", "body", "POST", "/v1/jobs", b'\xef\xbb\xbf\xff{}',
                     what="invalid UTF-8 before the body")
        expect_error(srv, 400, "invalid_argument", "state", "GET", "/v1/jobs?state=%ff", what="invalid UTF-8 state")
        expect_error(srv, 400, "invalid_argument", None, "GET", "/v1/jobs?%ff=1", what="invalid UTF-8 query name")
        expect_error(srv, 404, "not_found", "id", "GET", "/v1/jobs/job_%ff%fe", what="invalid UTF-8 job id")
        expect_error(srv, 404, "not_found", "id", "DELETE", "/v1/jobs/%c0%80", what="overlong UTF-8 job id")
        for field, value in (("steps", "1e400"), ("seed", "-1e400"), ("robots", "1E999"), ("steps", "1e-400e5")):
            body = '{"kind": "simulate", "environment": "e1", "%s": %s}' % (field, value)
            expect_error(srv, 400, "invalid_argument", "body", "POST", "/v1/jobs", body, what="%s: %s" % (field, value))
        expect_error(srv, 400, "invalid_argument", "config.reservoir.size", "POST", "/v1/jobs",
                     '{"kind": "experiment", "config": {"reservoir": {"size": 10, "size": 20}}}',
                     what="a duplicate nested key")
        expect_error(srv, 400, "invalid_argument", "kind", "POST", "/v1/jobs",
                     '{"kind": "simulate", "kind": "train", "environment": "e1"}', what="a duplicate key")
        # an inline experiment cannot make the server read a file of its choice
        for env in ("/etc/passwd", "../../etc/passwd", "e1.json"):
            st, j, _ = srv.request("POST", "/v1/jobs", {"kind": "experiment", "config": {
                "kind": "localisation", "environment": env}})
            check(st == 400 and is_error(j, "invalid_argument", "config.environment") and "root" not in str(j),
                  "an inline experiment's environment %r is refused as a path (%s %s)" % (env, st, str(j)[:120]))
        st, j, _ = srv.request("POST", "/v1/jobs", {"kind": "experiment", "config": {
            "kind": "tmaze", "environment": "e1", "sensitivity": {"environments": ["e1", "/etc/hosts"]}}})
        check(st == 400 and is_error(j, "invalid_argument", "config.sensitivity.environments[1]"),
              "a path among an inline experiment's environments is refused (%s %s)" % (st, str(j)[:120]))
        # 3. silent clamps and defaults
        expect_error(srv, 422, "limit_exceeded", "seed", "POST", "/v1/jobs",
                     '{"kind": "simulate", "environment": "e1", "steps": 10, "seed": 18446744073709551616}',
                     what="seed 2^64")
        expect_error(srv, 400, "invalid_argument", "seed", "POST", "/v1/jobs",
                     '{"kind": "simulate", "environment": "e1", "steps": 10, "seed": -1}', what="seed -1")
        expect_error(srv, 400, "invalid_argument", "steps", "POST", "/v1/jobs",
                     '{"kind": "simulate", "environment": "e1", "steps": null}', what="steps null")
        expect_error(srv, 400, "invalid_argument", "steps", "POST", "/v1/jobs",
                     '{"kind": "simulate", "environment": "e1", "steps": 0}', what="steps 0")
        for q in ("%205", "+5", "5%20", "0x5", "5.0", "", "99999999999999999999"):
            expect_error(srv, 400, "invalid_argument", "limit", "GET", "/v1/jobs?limit=" + q, what="limit=" + q)
        st, j, _ = srv.request("POST", "/v1/jobs", '{"kind": "simulate", "environment": "e1", "steps": 10, '
                               '"seed": 18446744073709551615}')
        check(st == 202 and j["request"]["seed"] == 18446744073709551615, "seed 2^64 - 1 is kept exactly")
        # 4. bodies: over the limit with a length, chunked over the limit, no length, not JSON
        expect_error(srv, 413, "payload_too_large", "body", "POST", "/v1/jobs", b"x",
                     headers={"Content-Length": "10000000000"}, what="a Content-Length over --max-body")
        st, j, _ = srv.request("POST", "/v1/jobs", None, {"Content-Type": "application/json", "Content-Length": None})
        check(st == 411 and is_error(j, "length_required"), "POST without Content-Length -> 411 at once")
        for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", None):
            st, j, _ = srv.request("POST", "/v1/jobs", '{"kind": "simulate", "environment": "e1", "steps": 10}',
                                   {"Content-Type": ctype})
            check(st == 415 and is_error(j, "unsupported_media_type", "Content-Type"),
                  "a body of type %s -> 415 (got %s)" % (ctype, st))
        st, j, _ = srv.request("POST", "/v1/jobs", '{"kind": "simulate", "environment": "e1", "steps": 10}',
                               {"Content-Type": "Application/JSON; charset=utf-8"})
        check(st == 202, "application/json with parameters is accepted")
        chunked_cap(srv)
        # 11. DNS rebinding and cross-site requests
        expect_error(srv, 403, "forbidden", "Host", "GET", "/v1/jobs", headers={"Host": "evil.example:%d" % srv.port},
                     what="a foreign Host name")
        expect_error(srv, 403, "forbidden", "Origin", "POST", "/v1/jobs",
                     '{"kind": "simulate", "environment": "e1", "steps": 10}',
                     headers={"Origin": "http://evil.example"}, what="a POST from a foreign origin")
        st, j, _ = srv.request("POST", "/v1/jobs", '{"kind": "simulate", "environment": "e1", "steps": 10}',
                               {"Origin": "http://127.0.0.1:%d" % srv.port})
        check(st == 202, "a POST from the server's own page is accepted")
        st, _, _ = srv.request("GET", "/healthz", headers={"Host": "localhost:%d" % srv.port})
        check(st == 200, "Host localhost is served")
        check(srv.alive(), "the server survives every bad input")
        srv.stop()
    # --allow-host and --allow-origin
    srv = Server(data, "--allow-host", "rcnav.lab", "--allow-origin", "http://notebook.lab:8888")
    st, _, _ = srv.request("GET", "/healthz", headers={"Host": "rcnav.lab:%d" % srv.port})
    check(st == 200, "--allow-host serves that name")
    st, _, h = srv.request("OPTIONS", "/v1/jobs", headers={"Origin": "http://notebook.lab:8888",
                                                           "Access-Control-Request-Method": "POST"})
    check(st == 204 and h.get("access-control-allow-origin") == "http://notebook.lab:8888" and
          "POST" in h.get("access-control-allow-methods", ""), "a CORS pre-flight from an allowed origin")
    st, j, h = srv.request("GET", "/v1/jobs", headers={"Origin": "http://notebook.lab:8888"})
    check(st == 200 and h.get("access-control-allow-origin") == "http://notebook.lab:8888", "CORS answer header")
    expect_error(srv, 403, "forbidden", "Origin", "OPTIONS", "/v1/jobs", headers={"Origin": "http://other.lab"},
                 what="a pre-flight from another origin")
    srv.stop()


def chunked_cap(srv):
    """A chunked body is cut at --max-body while it streams (413), and the server's memory stays small."""
    s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
    s.sendall(b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              b"Transfer-Encoding: chunked\r\n\r\n")
    chunk = b"%x\r\n%s\r\n" % (65536, b" " * 65536)
    sent = 0
    t0 = time.time()
    try:
        while sent < 200 << 20 and time.time() - t0 < 20:
            s.sendall(chunk)
            sent += 65536
    except OSError:
        pass  # the server closed the connection: good
    answer = b""
    try:
        s.settimeout(5)
        while True:
            b = s.recv(65536)
            if not b:
                break
            answer += b
    except OSError:
        pass
    s.close()
    check(sent < 64 << 20, "a chunked body is refused while it streams (%d MB sent of 200)" % (sent >> 20))
    check(answer.startswith(b"HTTP/1.1 413") or answer == b"",
          "a chunked body over --max-body -> 413 (%r)" % answer[:40])
    with open("/proc/%d/status" % srv.proc.pid) as f:
        hwm = [int(l.split()[1]) for l in f if l.startswith("VmHWM")][0]
    # reading and parsing 200 MB took 881 MB before; 500 MB leaves room for a sanitizer build's shadow memory
    check(hwm < 500 * 1024, "the server's peak memory stays small while refusing the chunked body (%d MB)" % (hwm >> 10))
    # a chunked body within the limit is read and parsed
    body = json.dumps({"kind": "simulate", "environment": "e1", "steps": 10}).encode()
    r = srv.raw(b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Type: application/json\r\n"
                b"Transfer-Encoding: chunked\r\n\r\n%x\r\n%s\r\n0\r\n\r\n" % (len(body), body))
    check(r is not None and r[0] == 202, "a small chunked body is accepted (%s)" % (r[0] if r else None))


# ---------------------------------------------------------------------------------------------
def case_slow_clients():
    """6. Half-sent requests and idle keep-alive connections do not starve the others."""
    srv = Server(os.path.join(WORK, "slow"), "--read-timeout", "5")
    held = []
    for _ in range(16):
        s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
        s.sendall(b"GET /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")  # never finished
        held.append(s)
    for _ in range(8):  # POSTs that promise a body and never send it
        s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
        s.sendall(b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 100\r\n\r\n{")
        held.append(s)
    idle = []
    for _ in range(64):  # keep-alive connections that made one request and wait
        c = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=10)
        c.request("GET", "/healthz")
        c.getresponse().read()
        idle.append(c)
    worst = 0.0
    ok = True
    for _ in range(20):
        t0 = time.time()
        st, _, _ = srv.request("GET", "/healthz", timeout=3)
        worst = max(worst, time.time() - t0)
        ok = ok and st == 200
    check(ok, "/healthz answers while 24 requests are half-sent and 64 keep-alive clients idle (worst %.3f s)" % worst)
    t0 = time.time()
    # the half-sent ones are dropped after --read-timeout
    closed = 0
    for s in held:
        s.settimeout(10)
        try:
            r = s.recv(100)
            closed += 1 if r == b"" or r.startswith(b"HTTP/1.1 4") else 0
        except OSError:
            closed += 1
        s.close()
    check(closed == len(held) and time.time() - t0 < 9,
          "half-sent requests are dropped after the read timeout (%d of %d, %.1f s)" % (closed, len(held), time.time() - t0))
    for c in idle:
        c.close()
    srv.stop()


# ---------------------------------------------------------------------------------------------
def case_time_limit():
    """5. A job over --max-job-seconds fails with code time_limit and frees its worker."""
    srv = Server(os.path.join(WORK, "time"), "--max-job-seconds", "1")
    long_job = srv.job({"kind": "simulate", "environment": "e1", "steps": 1000000})
    t0 = time.time()
    j = srv.wait_job(long_job, timeout=30)
    check(j is not None and j["state"] == "failed" and j["error"]["code"] == "time_limit",
          "a job over --max-job-seconds fails with code time_limit (%s)" % (j and j.get("error")))
    check(time.time() - t0 < 10, "and stops soon after the limit (%.1f s)" % (time.time() - t0))
    quick = srv.job({"kind": "simulate", "environment": "e1", "steps": 200})
    j = srv.wait_job(quick, timeout=30)
    check(j is not None and j["state"] == "succeeded", "the worker runs the next job")
    st, j, _ = srv.request("GET", "/v1/datasets")
    check(st == 200 and j["total"] == 1, "the timed-out job left no dataset")
    srv.stop()


# ---------------------------------------------------------------------------------------------
def case_full_disk():
    """7. A full disk fails the job (storage_full), removes its temporaries, and the service
    recovers when space returns."""
    disk = os.path.join(WORK, "disk")
    os.makedirs(disk)
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", disk],
                                           stderr=subprocess.DEVNULL).returncode != 0:
        SKIPPED.append("full disk (needs root to mount a small tmpfs)")
        print("SKIP: full disk (needs root to mount a small tmpfs)")
        return
    try:
        data = os.path.join(disk, "data")
        srv = Server(data)
        big = srv.job({"kind": "simulate", "environment": "e1", "steps": 400000})
        j = srv.wait_job(big, timeout=120)
        check(j is not None and j["state"] == "failed" and j["error"]["code"] == "storage_full",
              "a job that fills the disk fails with code storage_full (%s)" % str(j and (j["state"], j.get("error"))))
        left = [f for f in os.listdir(os.path.join(data, "datasets"))]
        check(left == [], "no temporary or partial dataset is left (%s)" % left)
        st, j, _ = srv.request("GET", "/v1/jobs")
        check(st == 200, "reads go on")
        # fill the device: new jobs are refused, /healthz says so, reads go on
        with open(os.path.join(disk, "filler"), "wb") as f:
            try:
                while True:
                    f.write(b"\0" * (1 << 20))
                    f.flush()
            except OSError:
                pass
        expect_error(srv, 507, "storage_full", None, "POST", "/v1/jobs",
                     {"kind": "simulate", "environment": "e1", "steps": 100}, what="a job on a full disk")
        st, j, _ = srv.request("GET", "/healthz")
        check(st == 200 and j["status"] == "degraded" and j["storage"]["low_space"], "/healthz says degraded")
        st, j, _ = srv.request("GET", "/v1/jobs/" + big)
        check(st == 200 and j["state"] == "failed", "reads go on while the disk is full")
        os.remove(os.path.join(disk, "filler"))
        st, j, _ = srv.request("GET", "/healthz")
        check(st == 200 and j["status"] == "ok", "/healthz is ok when space returns (%s)" % j)
        small = srv.job({"kind": "simulate", "environment": "e1", "steps": 500})
        j = srv.wait_job(small)
        check(j is not None and j["state"] == "succeeded", "jobs run again when space returns")
        check(srv.alive(), "the server survived the full disk")
        srv.stop()
        # the failed job is not run again at the next start
        srv = Server(data)
        time.sleep(0.5)
        st, j, _ = srv.request("GET", "/v1/jobs/" + big)
        check(j["state"] == "failed" and j["attempts"] == 1, "the failed job is not re-run after a restart")
        srv.stop()
    finally:
        subprocess.run(["umount", "-l", disk])


# ---------------------------------------------------------------------------------------------
def case_instances():
    """8, 9. A second server on a taken port or on a data directory in use exits with an error."""
    data = os.path.join(WORK, "inst")
    first = Server(data)
    second = subprocess.run([BIN, "serve", "--port", str(first.port), "--data-dir", os.path.join(WORK, "inst2"),
                             "--quiet"], capture_output=True, timeout=20)
    check(second.returncode != 0 and b"in use" in second.stderr,
          "a second server on a taken port exits with an error (rc %d: %s)" % (second.returncode, second.stderr[-200:]))
    second = subprocess.run([BIN, "serve", "--port", "0", "--data-dir", data, "--quiet"], capture_output=True, timeout=20)
    check(second.returncode != 0 and str(first.proc.pid).encode() in second.stderr,
          "a second server on a data directory in use exits naming the holder's pid (rc %d: %s)" %
          (second.returncode, second.stderr[-200:]))
    jobs = [first.job({"kind": "simulate", "environment": "e1", "steps": 100}) for _ in range(10)]
    found = sum(first.request("GET", "/v1/jobs/" + j)[0] == 200 for j in jobs)
    check(found == 10, "every job is found on the one server (%d of 10)" % found)
    first.stop()


# ---------------------------------------------------------------------------------------------
def case_signals_and_restarts():
    """10. A second SIGTERM while stopping does not kill the server; kill -9 mid-job: the job is
    retried at most --max-attempts times and the orphan files are removed at start-up."""
    data = os.path.join(WORK, "sig")
    srv = Server(data, "--grace", "3")
    # two robots of 1M steps (~3 s each, most of it writing the dataset; the rows limit is 2M): the job must outlast the
    # 3 s grace and the restarts below, or it succeeds before it is stopped (one robot did, on an idle CI)
    long_job = srv.job({"kind": "simulate", "environment": "e1", "steps": 1000000, "robots": 2})
    srv.wait_job(long_job, states=("running",))
    t0 = time.time()
    srv.proc.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    srv.proc.send_signal(signal.SIGTERM)
    rc = srv.proc.wait(30)
    took = time.time() - t0
    check(rc == 0, "a second SIGTERM while stopping: clean exit (rc %s)" % rc)
    check(took < 3 + 3, "SIGTERM honours --grace 3 (%.1f s)" % took)
    srv = Server(data, "--max-attempts", "2")
    st, j, _ = srv.request("GET", "/v1/jobs/" + long_job)
    check((j["state"], j["attempts"]) in (("queued", 0), ("running", 1)),
          "the job stopped by SIGTERM is queued again, its attempt not counted (%s, %s)" % (j["state"], j["attempts"]))
    srv.wait_job(long_job, states=("running",))
    srv.stop(signal.SIGKILL)  # attempt 1 dies
    os.makedirs(os.path.join(data, "datasets"), exist_ok=True)
    for junk in ("ds_0000000000000001.npz", "ds_0000000000000002.tmp.npz"):
        with open(os.path.join(data, "datasets", junk), "wb") as f:
            f.write(b"junk")
    srv = Server(data, "--max-attempts", "2")
    st, j, _ = srv.request("GET", "/v1/jobs/" + long_job)
    check(j["state"] in ("queued", "running"), "after one kill -9 the job is queued again (%s)" % j["state"])
    left = os.listdir(os.path.join(data, "datasets"))
    check(left == [], "orphan and temporary files are removed at start-up (%s)" % left)
    srv.wait_job(long_job, states=("running",))
    srv.stop(signal.SIGKILL)  # attempt 2 dies
    srv = Server(data, "--max-attempts", "2")
    st, j, _ = srv.request("GET", "/v1/jobs/" + long_job)
    check(j["state"] == "failed" and j["error"]["code"] == "too_many_attempts" and j["attempts"] == 2,
          "after --max-attempts interrupted runs the job fails for good (%s, attempts %s)" %
          (j.get("error"), j.get("attempts")))
    srv.stop()


def case_dataset_uploads():
    """Dataset files from a hostile client: a chunked upload past --max-dataset-bytes is cut while
    it streams, a zip bomb and cut or garbage files are 4xx naming the body, and the server lives."""
    import io
    import zipfile
    srv = Server(os.path.join(WORK, "uploads"), "--max-dataset-bytes", str(1 << 20))
    s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
    s.sendall(b"POST /v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/csv\r\n"
              b"Transfer-Encoding: chunked\r\n\r\n")
    chunk = b"%x\r\n%s\r\n" % (65536, b"1,2\n" * 16384)
    sent = 0
    try:
        while sent < 50 << 20:
            s.sendall(chunk)
            sent += 65536
    except OSError:
        pass
    s.close()
    check(sent < 32 << 20, "a chunked upload is refused while it streams (%d MB sent of 50)" % (sent >> 20))
    # a deflated member that unpacks to 1 GB: refused before it is unpacked (the cap follows
    # --max-dataset-bytes)
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (134217728,), }"
    header += b" " * (117 - len(header)) + b"\n"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("a.npy", b"\x93NUMPY\x01\x00v\x00" + header + b"\x00" * (1 << 30))
    bomb = buf.getvalue()
    st, j, _ = srv.request("POST", "/v1/datasets", bomb, {"Content-Type": "application/octet-stream"})
    check(st == 422 and is_error(j, "limit_exceeded", "body"),
          "a zip bomb (%d KB) is refused before unpacking (%s %s)" % (len(bomb) >> 10, st, j))
    for what, body in (("a cut .npz", bomb[: len(bomb) // 2]), ("garbage", bytes(range(256)) * 8),
                       ("a cut .npy", b"\x93NUMPY\x01\x00\xff\xff{'descr'"),
                       ("invalid UTF-8 names", b"a,\xff\xfe\n1,2\n")):
        st, j, _ = srv.request("POST", "/v1/datasets", body, {"Content-Type": "application/octet-stream"})
        check(st == 400 and is_error(j, "invalid_argument", "body"), "%s -> 400 on body (%s %s)" % (what, st, j))
    st, j, _ = srv.request("GET", "/v1/datasets")
    check(st == 200 and j["total"] == 0, "nothing was stored (%s)" % j)
    check(srv.alive(), "the server survived the uploads")
    srv.stop()

def main():
    if not os.access(BIN, os.X_OK):
        print("hostile: no binary at", BIN)
        return 2
    try:
        cases = (case_bad_input, case_slow_clients, case_time_limit, case_instances, case_signals_and_restarts,
                 case_full_disk, case_dataset_uploads)
        only = os.environ.get("RCNAV_HOSTILE_CASES")  # e.g. "full_disk,instances" while developing
        if only:
            cases = [c for c in cases if c.__name__[len("case_"):] in only.split(",")]
        for case in cases:
            t0 = time.time()
            n0 = len(FAILED)
            try:
                case()
            except Exception as e:  # a case that cannot go on is one failure, the others still run
                check(False, "%s raised %r" % (case.__name__, e))
            print("hostile: %s %s (%.1f s)" % (case.__name__, "ok" if len(FAILED) == n0 else "FAILED", time.time() - t0),
                  flush=True)
    finally:
        shutil.rmtree(WORK, ignore_errors=True)
    print("hostile: %d passed, %d failed, %d skipped" % (len(PASSED), len(FAILED), len(SKIPPED)))
    return 1 if FAILED else 0


if __name__ == "__main__":
    sys.exit(main())
