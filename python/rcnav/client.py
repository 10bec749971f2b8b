"""A REST client of the rcnav job service (``rcnav serve``, docs/server.md), standard library only.

>>> client = Client("http://127.0.0.1:8080")            # doctest: +SKIP
>>> job = client.wait(client.submit({"kind": "simulate", "environment": "e1", "steps": 2000}))  # doctest: +SKIP

Every non-2xx answer raises :class:`rcnav.errors.ServerError` (a ``RequestRejected`` for 4xx, a
``ServerFailure`` for 5xx); 429 and 503 answers carrying ``Retry-After`` are retried up to
``retries`` times first. Each request opens its own connection, so one client can be shared by
threads.
"""

from __future__ import annotations

import http.client
import io
import json
import os
import socket
import time
import urllib.parse
from dataclasses import dataclass, field
from typing import Any, BinaryIO, Callable, Dict, List, Mapping, NamedTuple, Optional, Tuple, Union

from .errors import (ConnectionFailed, JobCancelled, JobFailed, ServerError, WaitTimeout)

__all__ = ["Client", "Job", "Progress", "TERMINAL_STATES"]

#: the states a job does not leave
TERMINAL_STATES = frozenset({"succeeded", "failed", "cancelled"})

_USER_AGENT = "rcnav-python-client"
_CHUNK = 1 << 16
_RETRY_STATUSES = (429, 503)

PathLike = Union[str, "os.PathLike[str]"]
JobRef = Union["Job", str]


class Progress(NamedTuple):
    """A job's progress: the stage it is in (``"trials 41-80 of 200"``, ``"done"``) and the
    fraction done in [0, 1]."""

    stage: str
    fraction: float


@dataclass
class Job:
    """A job as the server last described it (``GET /v1/jobs/{id}``).

    ``data`` is the whole JSON object (``timings``, ``request``, ``estimate``, ``attempts``, ...);
    the common fields are attributes. A ``Job`` is a snapshot: :meth:`Client.job` or
    :meth:`Client.wait` give a fresh one.
    """

    id: str
    kind: str
    state: str
    progress: Progress = Progress("", 0.0)
    metrics: Optional[Dict[str, Any]] = None
    error: Optional[Dict[str, Any]] = None
    subject: str = ""
    data: Dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Job":
        """A ``Job`` from the server's JSON object of a job."""
        p = d.get("progress") or {}
        return cls(id=str(d["id"]), kind=str(d.get("kind", "")), state=str(d.get("state", "")),
                   progress=Progress(str(p.get("stage", "")), float(p.get("fraction", 0.0) or 0.0)),
                   metrics=d.get("metrics"), error=d.get("error"), subject=str(d.get("subject", "")),
                   data=dict(d))

    @property
    def done(self) -> bool:
        """True once the job is in a terminal state (succeeded, failed or cancelled)."""
        return self.state in TERMINAL_STATES

    @property
    def succeeded(self) -> bool:
        """True when the job succeeded (its result can be read)."""
        return self.state == "succeeded"


def _job_id(job_or_id: JobRef) -> str:
    if isinstance(job_or_id, Job):
        return job_or_id.id
    if isinstance(job_or_id, str) and job_or_id:
        return job_or_id
    raise TypeError(f"expected a Job or a job id string, got {job_or_id!r}")


def _names(value: Union[None, str, List[str], Tuple[str, ...]], what: str) -> Optional[str]:
    """A list of column names as the query's comma-separated list."""
    if value is None:
        return None
    if isinstance(value, str):
        return value
    names = [str(v) for v in value]
    for n in names:
        if "," in n:
            raise ValueError(f"{what}: the column name {n!r} has a comma, which the query cannot carry")
    return ",".join(names)


class _Body:
    """A request body that can be sent again (a retry): bytes, a file opened from a path per
    attempt, or a caller's file object (rewound when it is seekable)."""

    def __init__(self, source: Union[bytes, bytearray, memoryview, PathLike, BinaryIO]) -> None:
        self._path: Optional[str] = None
        self._bytes: Optional[bytes] = None
        self._file: Optional[BinaryIO] = None
        self._start: Optional[int] = None
        self._opened: Optional[BinaryIO] = None
        if isinstance(source, (bytes, bytearray, memoryview)):
            self._bytes = bytes(source)
        elif isinstance(source, (str, os.PathLike)):
            self._path = os.fspath(source)
            if not os.path.isfile(self._path):
                raise FileNotFoundError(f"no dataset file {self._path!r}")
        elif hasattr(source, "read"):
            self._file = source
            try:
                self._start = source.tell() if source.seekable() else None
            except (AttributeError, OSError, io.UnsupportedOperation):
                self._start = None
        else:
            raise TypeError(f"expected a path, bytes or a binary file object, got {type(source).__name__}")

    @property
    def name(self) -> str:
        """The file name when there is one (to guess the content type), else ``""``."""
        if self._path is not None:
            return self._path
        return str(getattr(self._file, "name", "") or "")

    def open(self, attempt: int) -> Tuple[Any, Optional[int]]:
        """The body for one attempt and its length (``None``: unknown, sent chunked)."""
        if self._bytes is not None:
            return self._bytes, len(self._bytes)
        if self._path is not None:
            self.close()
            self._opened = open(self._path, "rb")
            return self._opened, os.fstat(self._opened.fileno()).st_size
        assert self._file is not None
        if attempt > 0:
            if self._start is None:
                raise _NoRetry()
            self._file.seek(self._start)
        return self._file, self._remaining(self._file)

    def _remaining(self, f: BinaryIO) -> Optional[int]:
        try:
            pos = f.tell()
            size = os.fstat(f.fileno()).st_size
            return max(0, size - pos)
        except (AttributeError, OSError, io.UnsupportedOperation, ValueError):
            pass
        try:
            if f.seekable():
                pos = f.tell()
                end = f.seek(0, io.SEEK_END)
                f.seek(pos)
                return end - pos
        except (AttributeError, OSError, io.UnsupportedOperation):
            pass
        return None

    def close(self) -> None:
        """Closes the file this body opened (never a caller's file object)."""
        if self._opened is not None:
            self._opened.close()
            self._opened = None


class _NoRetry(Exception):
    """The body cannot be sent again (a non-seekable stream)."""


class Client:
    """A client of one rcnav job service.

    Args:
        url: the server's base URL, e.g. ``"http://127.0.0.1:8080"`` (``https://`` works too, and
            a path prefix when the service sits behind a reverse proxy).
        token: the service's ``--token``; sent as ``Authorization: Bearer <token>``.
        timeout: seconds a connection or a read may take before ``TimeoutError``.
        retries: how many times a 429 (queue full) or 503 (shutting down) answer carrying
            ``Retry-After`` is retried, after waiting that long, before ``ServerError`` is raised.
        max_retry_wait: the longest wait honoured for one ``Retry-After``, in seconds.
    """

    def __init__(self, url: str, token: Optional[str] = None, timeout: float = 30,
                 retries: int = 3, max_retry_wait: float = 60.0) -> None:
        parts = urllib.parse.urlsplit(url if "://" in url else "http://" + url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"not an http(s) URL: {url!r}")
        if retries < 0:
            raise ValueError("retries must be >= 0")
        self.url: str = f"{parts.scheme}://{parts.netloc}{parts.path.rstrip('/')}"
        self.token: Optional[str] = token
        self.timeout: float = timeout
        self.retries: int = retries
        self.max_retry_wait: float = max_retry_wait
        self._scheme = parts.scheme
        self._host = parts.hostname
        self._port = parts.port
        self._prefix = parts.path.rstrip("/")

    def __repr__(self) -> str:
        return f"Client({self.url!r}{', token=...' if self.token else ''})"

    # ---- jobs --------------------------------------------------------------------------------

    def submit(self, request: Optional[Mapping[str, Any]] = None, **fields: Any) -> Job:
        """Submits a job (``POST /v1/jobs``) and returns it, queued.

        ``request`` is the job's JSON body (``{"kind": "train", "dataset": ..., ...}``,
        docs/server.md "Job kinds"); keyword arguments are merged into it, so
        ``submit(kind="simulate", environment="e1")`` works too. A request the server refuses
        raises ``ServerError`` (400 naming the field, 404 an unknown id, 422 over a limit).
        """
        body: Dict[str, Any] = dict(request or {})
        body.update(fields)
        return Job.from_json(self._json("POST", "/v1/jobs", json_body=body))

    def job(self, job_or_id: JobRef) -> Job:
        """The job now (``GET /v1/jobs/{id}``): state, progress, metrics, error."""
        return Job.from_json(self._json("GET", f"/v1/jobs/{_quote(_job_id(job_or_id))}"))

    def jobs(self, state: Optional[str] = None, limit: int = 50, offset: int = 0) -> List[Job]:
        """The jobs, newest first (``GET /v1/jobs``): at most ``limit`` (<= 200) from ``offset``,
        only those in ``state`` (queued, running, succeeded, failed, cancelled) when given.
        Their ``data`` leaves out the request."""
        q: Dict[str, Any] = {"limit": limit, "offset": offset}
        if state is not None:
            q["state"] = state
        page = self._json("GET", "/v1/jobs", query=q)
        return [Job.from_json(j) for j in page.get("items", [])]

    def wait(self, job_or_id: JobRef, poll: float = 0.2, timeout: Optional[float] = None,
             progress: Optional[Callable[[str, float], Any]] = None) -> Job:
        """Polls the job every ``poll`` seconds until it is finished and returns it.

        ``progress(stage, fraction)`` is called whenever the stage or the fraction changed since
        the last poll (and for the first one). Raises :class:`~rcnav.errors.JobFailed` (with the
        job's error ``code``, ``message`` and ``field``) when it failed,
        :class:`~rcnav.errors.JobCancelled` when it was cancelled, and
        :class:`~rcnav.errors.WaitTimeout` (a ``TimeoutError``) when ``timeout`` seconds passed
        first — the job itself goes on.
        """
        jid = _job_id(job_or_id)
        deadline = None if timeout is None else time.monotonic() + timeout
        last: Optional[Progress] = None
        while True:
            job = self.job(jid)
            if progress is not None and job.progress != last:
                last = job.progress
                progress(job.progress.stage, job.progress.fraction)
            if job.done:
                break
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                raise WaitTimeout(f"job {jid} is still {job.state} after {timeout} s", job)
            time.sleep(poll if deadline is None else max(0.0, min(poll, deadline - now)))
        if job.state == "failed":
            err = job.error or {}
            code, msg, fld = (str(err.get("code") or ""), str(err.get("message") or ""),
                              str(err.get("field") or ""))
            where = f" on field '{fld}'" if fld else ""
            raise JobFailed(f"job {jid} ({job.kind}) failed: {code}{where}: {msg}", job, code, msg, fld)
        if job.state == "cancelled":
            raise JobCancelled(f"job {jid} ({job.kind}) was cancelled", job)
        return job

    def result(self, job_or_id: JobRef) -> Dict[str, Any]:
        """The finished job's full result document (``GET /v1/jobs/{id}/result``): metrics and
        arrays. ``ServerError`` 409 while it is queued or running, 410 when it failed or was
        cancelled."""
        return self._json("GET", f"/v1/jobs/{_quote(_job_id(job_or_id))}/result")

    def partial(self, job_or_id: JobRef) -> Optional[Dict[str, Any]]:
        """A running job's result so far (``GET /v1/jobs/{id}/partial``; a sweep's leaderboard
        of the trials done: ``{"partial": true, "trials_done", "trials", "scores",
        "leaderboard"}``), or ``None`` when it has none yet or has finished. An unknown job id
        still raises ``ServerError`` 404."""
        jid = _job_id(job_or_id)
        try:
            return self._json("GET", f"/v1/jobs/{_quote(jid)}/partial")
        except ServerError as e:
            # the job exists but has no partial result: the 404 body also says the job's state
            if e.status == 404 and isinstance(e.body, Mapping) and "state" in e.body:
                return None
            raise

    def cancel(self, job_or_id: JobRef) -> Job:
        """Cancels the job (``DELETE /v1/jobs/{id}``) and returns it: ``cancelled`` when it was
        queued, still ``running`` (with ``cancel_requested``) when it stops at its next step —
        :meth:`wait` then raises ``JobCancelled``. ``ServerError`` 409 when it already finished."""
        return Job.from_json(self._json("DELETE", f"/v1/jobs/{_quote(_job_id(job_or_id))}"))

    # ---- datasets ----------------------------------------------------------------------------

    def upload_dataset(self, path_or_bytes: Union[PathLike, bytes, bytearray, memoryview, BinaryIO],
                       inputs: Optional[List[str]] = None, outputs: Optional[List[str]] = None,
                       sequence: Optional[str] = None, name: Optional[str] = None,
                       format: Optional[str] = None, columns: Optional[List[str]] = None) -> Dict[str, Any]:
        """Uploads a dataset file (``POST /v1/datasets``) and returns the stored dataset
        (``id``, ``meta``, ``created``: False when that table with those roles was stored already).

        ``path_or_bytes``: a path (streamed from the file, never read into memory), the file's
        bytes, or a binary file object (streamed from its position). The file is a CSV with a
        header, a ``.npy`` or a ``.npz`` (docs/datasets.md); ``format`` (``"csv"``, ``"npy"``,
        ``"npz"``) overrides the server's guess. ``inputs`` / ``outputs``: the column roles (the
        train job's defaults), ``sequence``: a column of sequence ids, ``name``: a label,
        ``columns``: names for the columns of a ``.npy``. A malformed file is ``ServerError`` 400
        on field ``body`` naming the line and column.
        """
        body = _Body(path_or_bytes)
        q: Dict[str, Any] = {}
        for key, value in (("format", format), ("columns", _names(columns, "columns")),
                           ("inputs", _names(inputs, "inputs")), ("outputs", _names(outputs, "outputs")),
                           ("sequence", sequence), ("name", name)):
            if value is not None:
                q[key] = value
        is_csv = (format or "").lower() == "csv" or (format is None and body.name.lower().endswith(".csv"))
        ctype = "text/csv" if is_csv else "application/octet-stream"
        try:
            return self._json("POST", "/v1/datasets", query=q, body=body, content_type=ctype)
        finally:
            body.close()

    def task_dataset(self, task: str, **params: Any) -> Dict[str, Any]:
        """Generates and stores a standard task dataset (``POST /v1/datasets/tasks``):
        ``task`` is ``"mackey_glass"``, ``"lorenz63"``, ``"narma"``, ``"memory_capacity"`` or
        ``"sine"``; ``params`` its fields (``length``, ``seed``, ...). Returns the dataset."""
        return self._json("POST", "/v1/datasets/tasks", json_body={"task": task, **params})

    def datasets(self) -> List[Dict[str, Any]]:
        """Every stored dataset (``GET /v1/datasets``, all pages): ``id``, ``job_id``,
        ``created_at``, ``meta``."""
        return self._all("/v1/datasets")

    def dataset(self, dataset_id: str) -> Dict[str, Any]:
        """One stored dataset (``GET /v1/datasets/{id}``)."""
        return self._json("GET", f"/v1/datasets/{_quote(dataset_id)}")

    def delete_dataset(self, dataset_id: str) -> Dict[str, Any]:
        """Deletes a dataset (``DELETE /v1/datasets/{id}``): ``{"id", "deleted": true}``.
        ``ServerError`` 409 while a queued or running job uses it, 404 when unknown."""
        return self._json("DELETE", f"/v1/datasets/{_quote(dataset_id)}")

    def download_dataset(self, dataset_id: str, path: PathLike) -> str:
        """Streams the dataset's stored ``.npz`` (``GET /v1/datasets/{id}/download``) to ``path``
        (a directory: ``<id>.npz`` in it) and returns the file's path."""
        return self._download(f"/v1/datasets/{_quote(dataset_id)}/download", dataset_id, path)

    # ---- models ------------------------------------------------------------------------------

    def models(self) -> List[Dict[str, Any]]:
        """Every stored model (``GET /v1/models``, all pages): ``id``, ``job_id``,
        ``created_at``, ``meta`` (channels, readout options, λ)."""
        return self._all("/v1/models")

    def model(self, model_id: str) -> Dict[str, Any]:
        """One stored model (``GET /v1/models/{id}``)."""
        return self._json("GET", f"/v1/models/{_quote(model_id)}")

    def download_model(self, model_id: str, path: PathLike) -> str:
        """Streams the model as one ``.npz`` (``GET /v1/models/{id}/download``: ``w_res_*`` CSR
        arrays, ``w_in``, ``w_fb``, ``bias``, ``w_out`` and ``meta``, uint8 JSON) to ``path`` (a
        directory: ``<id>.npz`` in it) and returns the file's path."""
        return self._download(f"/v1/models/{_quote(model_id)}/download", model_id, path)

    # ---- service -----------------------------------------------------------------------------

    def health(self) -> Dict[str, Any]:
        """``GET /healthz``: ``{"status": "ok" | "degraded", "version", "accepting", "storage"}``
        (needs no token)."""
        return self._json("GET", "/healthz")

    # ---- HTTP --------------------------------------------------------------------------------

    def _all(self, path: str) -> List[Dict[str, Any]]:
        items: List[Dict[str, Any]] = []
        offset: Optional[int] = 0
        while offset is not None:
            page = self._json("GET", path, query={"limit": 200, "offset": offset})
            items.extend(page.get("items", []))
            nxt = page.get("next_offset")
            offset = int(nxt) if nxt is not None and int(nxt) > offset else None
        return items

    def _json(self, method: str, path: str, *, query: Optional[Mapping[str, Any]] = None,
              json_body: Any = None, body: Optional[_Body] = None,
              content_type: Optional[str] = None) -> Any:
        if json_body is not None:
            body = _Body(json.dumps(json_body, allow_nan=False).encode("utf-8"))
            content_type = "application/json"
        status, headers, data = self._request(method, path, query=query, body=body,
                                              content_type=content_type)
        if not data:
            return None
        return json.loads(data.decode("utf-8"))

    def _download(self, path: str, ident: str, dest: PathLike) -> str:
        target = os.fspath(dest)
        if os.path.isdir(target):
            target = os.path.join(target, f"{ident}.npz")
        tmp = f"{target}.part"
        try:
            with open(tmp, "wb") as out:
                self._request("GET", path, sink=out)
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        return target

    def _connection(self) -> http.client.HTTPConnection:
        if self._scheme == "https":
            return http.client.HTTPSConnection(self._host, self._port, timeout=self.timeout,
                                               blocksize=_CHUNK)
        return http.client.HTTPConnection(self._host, self._port, timeout=self.timeout,
                                          blocksize=_CHUNK)

    def _request(self, method: str, path: str, *, query: Optional[Mapping[str, Any]] = None,
                 body: Optional[_Body] = None, content_type: Optional[str] = None,
                 sink: Optional[BinaryIO] = None) -> Tuple[int, http.client.HTTPMessage, bytes]:
        """Sends one request (retrying 429/503 with Retry-After) and returns (status, headers,
        body); with ``sink`` a 2xx body is streamed into it instead. Non-2xx raises ServerError."""
        target = self._prefix + path
        if query:
            target += "?" + urllib.parse.urlencode(query)
        url = self.url + target[len(self._prefix):]
        headers = {"Accept": "application/json", "User-Agent": _USER_AGENT}
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        if content_type:
            headers["Content-Type"] = content_type
        attempt = 0
        reconnected = False
        last_error: Optional[ServerError] = None
        while True:
            conn = self._connection()
            try:
                payload, length = (None, None)
                if body is not None:
                    try:
                        payload, length = body.open(attempt)
                    except _NoRetry:
                        assert last_error is not None  # only a retry re-opens a body
                        raise last_error
                h = dict(headers)
                if length is not None:
                    h["Content-Length"] = str(length)
                # (no length: http.client sends the file chunked; no body: Content-Length 0 on POST)
                try:
                    try:
                        conn.request(method, target, body=payload, headers=h)
                    except (BrokenPipeError, ConnectionResetError):
                        # the server answered before it read the whole body (a 413 over its
                        # limit) and closed: its answer is usually still in the socket
                        resp = _early_answer(conn, method)
                        if resp is None:
                            raise
                    else:
                        resp = conn.getresponse()
                except (ConnectionRefusedError, socket.gaierror) as e:
                    raise ConnectionFailed(f"cannot connect to the rcnav server at {self.url}: {e}", self.url) from e
                except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError) as e:
                    # a server that dropped the connection early: once more for reads, and for
                    # a body it refused while we still sent it, the answer may be lost: report it
                    if method == "GET" and not reconnected:
                        reconnected = True
                        continue
                    raise ConnectionFailed(f"the rcnav server at {self.url} closed the connection "
                                           f"during {method} {url}: {e}", self.url) from e
                except socket.timeout as e:
                    raise TimeoutError(f"{method} {url}: no answer within {self.timeout} s") from e
                except OSError as e:
                    raise ConnectionFailed(f"cannot reach the rcnav server at {self.url}: {e}", self.url) from e
                status = resp.status
                if 200 <= status < 300:
                    try:
                        if sink is not None:
                            _copy(resp, sink, url)
                            return status, resp.headers, b""
                        return status, resp.headers, resp.read()
                    except socket.timeout as e:
                        raise TimeoutError(f"{method} {url}: the answer stalled for {self.timeout} s") from e
                data = resp.read()
                retry_after = _retry_after(resp.headers.get("Retry-After"))
                err = ServerError.from_response(status, _decode(data, resp.headers), retry_after, method, url)
                if (status in _RETRY_STATUSES and retry_after is not None and attempt < self.retries):
                    last_error = err
                    attempt += 1
                    conn.close()
                    time.sleep(min(retry_after, self.max_retry_wait))
                    continue
                raise err
            finally:
                conn.close()


def _early_answer(conn: http.client.HTTPConnection, method: str) -> Optional[http.client.HTTPResponse]:
    """The answer a server sent before it stopped reading the request, if it can be read."""
    if conn.sock is None:
        return None
    try:
        resp = conn.response_class(conn.sock, method=method)
        resp.begin()
        return resp
    except (OSError, http.client.HTTPException):
        return None


def _copy(resp: http.client.HTTPResponse, sink: BinaryIO, url: str) -> None:
    expected = resp.getheader("Content-Length")
    n = 0
    while True:
        chunk = resp.read(_CHUNK)
        if not chunk:
            break
        sink.write(chunk)
        n += len(chunk)
    if expected is not None and expected.isdigit() and int(expected) != n:
        raise ConnectionFailed(f"GET {url}: the download stopped after {n} of {expected} bytes")


def _retry_after(value: Optional[str]) -> Optional[float]:
    if value is None:
        return None
    try:
        return max(0.0, float(value.strip()))
    except ValueError:
        return None  # an HTTP date: not sent by rcnav; no retry


def _decode(data: bytes, headers: http.client.HTTPMessage) -> Any:
    text = data.decode("utf-8", errors="replace")
    try:
        return json.loads(text)
    except ValueError:
        return text


def _quote(segment: str) -> str:
    return urllib.parse.quote(str(segment), safe="")
