"""The exceptions of the rcnav package, shared by the REST client and the engine bindings.

Hierarchy::

    RcnavError(Exception)                  every error this package raises on purpose
    ├── ConfigError(RcnavError, ValueError)      a bad argument to the engine (bindings)
    ├── ServerError(RcnavError)                  the server answered with a non-2xx status
    │   ├── RequestRejected(ServerError, ValueError)   4xx: the request was wrong
    │   └── ServerFailure(ServerError, RuntimeError)   5xx: the server could not serve it
    ├── ConnectionFailed(RcnavError, ConnectionError)  no connection to the server at all
    └── JobError(RcnavError)                     a job ended without a result (Client.wait)
        ├── JobFailed(JobError, RuntimeError)        state "failed"; carries the job's error
        ├── JobCancelled(JobError)                   state "cancelled"
        └── WaitTimeout(JobError, TimeoutError)      Client.wait's timeout passed first

Catch ``ServerError`` and look at ``.status`` / ``.code`` / ``.field`` to tell the server's
answers apart, or catch the standard bases (``ValueError`` for a bad request, ``RuntimeError``
for a failure on the server's side).
"""

from __future__ import annotations

import re
from typing import Any, Mapping, Optional

__all__ = [
    "RcnavError",
    "ConfigError",
    "ServerError",
    "RequestRejected",
    "ServerFailure",
    "ConnectionFailed",
    "JobError",
    "JobFailed",
    "JobCancelled",
    "WaitTimeout",
]


# "name: ...", "a.b[2]: ...", "ridge, cv: ..." -> the field(s) before the first ": "
_FIELD = re.compile(r"^([A-Za-z_][\w.\[\]]*(?:, [A-Za-z_][\w.\[\]]*)*): ")


class RcnavError(Exception):
    """Base class of every exception the rcnav package raises on purpose."""


class ConfigError(RcnavError, ValueError):
    """A bad argument or configuration given to the engine or to a function of the package.

    Attributes:
        field: the argument or configuration field the error is about (``"space.leak_rate[0]"``,
            ``"warmup"``, ``"X[3]"``): the text before the message's first ``": "``.
        code: ``"invalid_argument"``, ``"limit"``, ``"unprocessable"``, ... (the engine's error
            codes; ``"invalid_argument"`` for the checks made in Python).
    """

    def __init__(self, message: str = "", field: Optional[str] = None, code: str = "invalid_argument") -> None:
        super().__init__(message)
        if field is None:
            m = _FIELD.match(message)
            field = m.group(1) if m else ""
        self.field = field
        self.code = code


class ServerError(RcnavError):
    """The server answered with a non-2xx status.

    Raised as one of its two subclasses: :class:`RequestRejected` (4xx, also a ``ValueError``)
    or :class:`ServerFailure` (5xx and anything else, also a ``RuntimeError``); build one with
    :meth:`from_response`.

    Attributes:
        status: the HTTP status (e.g. 400).
        code: the error code of the server's error body (``"invalid_argument"``, ``"not_found"``,
            ``"queue_full"``, ...), or ``""`` when the body had none.
        message: the server's message.
        field: the request field the error is about (``"reservoir.size"``, ``"body"``,
            ``"inputs[1]"``), ``""`` when none.
        retry_after: seconds from the ``Retry-After`` header (429, 503, 507), else ``None``.
        method, url: the request that got this answer.
        body: the decoded JSON body (a dict), or the raw text when it was not JSON.
    """

    status: int
    code: str
    message: str
    field: str
    retry_after: Optional[float]
    method: str
    url: str
    body: Any

    def __init__(self, status: int, code: str = "", message: str = "", field: str = "",
                 retry_after: Optional[float] = None, method: str = "", url: str = "",
                 body: Any = None) -> None:
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.retry_after = retry_after
        self.method = method
        self.url = url
        self.body = body
        super().__init__(self._text())

    def _text(self) -> str:
        where = f" on field '{self.field}'" if self.field else ""
        what = f"{self.code}{where}: {self.message}" if self.code else (self.message or "no error body")
        req = f" ({self.method} {self.url})" if self.method else ""
        return f"HTTP {self.status} {what}{req}"

    def __reduce__(self):  # picklable with its attributes (e.g. across multiprocessing)
        return (type(self), (self.status, self.code, self.message, self.field, self.retry_after,
                             self.method, self.url, self.body))

    @staticmethod
    def from_response(status: int, body: Any, retry_after: Optional[float] = None,
                      method: str = "", url: str = "") -> "ServerError":
        """The exception for an answer: ``RequestRejected`` for 4xx, ``ServerFailure`` otherwise.

        ``body`` is the decoded answer; the server's error shape
        ``{"error": {"code", "message", "field"}}`` fills ``code``, ``message`` and ``field``.
        """
        code = message = field = ""
        err = body.get("error") if isinstance(body, Mapping) else None
        if isinstance(err, Mapping):
            code = str(err.get("code") or "")
            message = str(err.get("message") or "")
            field = str(err.get("field") or "")
        elif isinstance(body, str):
            message = body.strip()[:500]
        cls = RequestRejected if 400 <= status < 500 else ServerFailure
        return cls(status, code, message, field, retry_after, method, url, body)


class RequestRejected(ServerError, ValueError):
    """A 4xx answer: the request was malformed, unknown, unauthorised, too large or conflicting."""


class ServerFailure(ServerError, RuntimeError):
    """A 5xx answer: the server failed, is shutting down (503) or its disk is full (507)."""


class ConnectionFailed(RcnavError, ConnectionError):
    """No HTTP answer at all: connection refused, unknown host, reset before an answer.

    Attributes:
        url: the server's URL the client was given.
    """

    url: str

    def __init__(self, message: str, url: str = "") -> None:
        self.url = url
        super().__init__(message)

    def __reduce__(self):
        return (type(self), (str(self), self.url))


class JobError(RcnavError):
    """A job ended without a result. ``job`` is the job as last read from the server."""

    job: Any

    def __init__(self, message: str, job: Any = None) -> None:
        self.job = job
        super().__init__(message)

    def __reduce__(self):
        return (type(self), (str(self), self.job))


class JobFailed(JobError, RuntimeError):
    """The job failed. ``code``, ``message`` and ``field`` are the job's stored ``error``
    (e.g. code ``"time_limit"``, ``"storage_full"``, ``"too_many_attempts"``)."""

    code: str
    message: str
    field: str

    def __init__(self, message: str, job: Any = None, code: str = "", error_message: str = "",
                 field: str = "") -> None:
        super().__init__(message, job)
        self.code = code
        self.message = error_message
        self.field = field

    def __reduce__(self):
        return (type(self), (str(self), self.job, self.code, self.message, self.field))


class JobCancelled(JobError):
    """The job was cancelled (``DELETE /v1/jobs/{id}``, or a shutdown that gave up on it)."""


class WaitTimeout(JobError, TimeoutError):
    """``Client.wait`` gave up: the job was not finished within the timeout (it goes on running)."""
