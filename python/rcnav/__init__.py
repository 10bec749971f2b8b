"""rcnav for Python: a REST client of the job service and the C++ engine's bindings (docs/python.md).

``rcnav.Client`` and the exceptions (``rcnav.errors``) are pure Python and always importable.
The engine names (``rcnav.ESN``, ...) need the compiled extension ``rcnav._rcnav``; without it
they raise an ``ImportError`` saying how to build it.
"""

from __future__ import annotations

import importlib
from typing import Any, Dict, List

# ---- always available: the REST client and the shared exceptions -------------------------------
from .errors import (ConfigError, ConnectionFailed, JobCancelled, JobError, JobFailed, RcnavError,
                     RequestRejected, ServerError, ServerFailure, WaitTimeout)
from .client import Client, Job, Progress

_CLIENT_NAMES: List[str] = [
    "Client", "Job", "Progress",
    "RcnavError", "ConfigError", "ServerError", "RequestRejected", "ServerFailure",
    "ConnectionFailed", "JobError", "JobFailed", "JobCancelled", "WaitTimeout",
]

# ---- the engine (compiled extension rcnav._rcnav, built by CMake) ------------------------------
# Engine bindings: list every public engine name here. A name is looked up in the submodule
# _ENGINE_HOMES gives it (e.g. "ESN" -> rcnav/esn.py), else in the extension itself; the lookup
# happens on first use (module __getattr__), so `import rcnav` works without the extension.
_ENGINE_NAMES: List[str] = ["ESN", "load", "sweep", "Leaderboard", "datasets"]
# name -> its submodule; a name that is its own submodule's name is that module (rcnav.datasets)
_ENGINE_HOMES: Dict[str, str] = {"ESN": "esn", "load": "esn", "sweep": "sweeps", "Leaderboard": "sweeps",
                                 "datasets": "datasets"}


def _engine() -> Any:
    """The compiled extension ``rcnav._rcnav``, or an ``ImportError`` saying how to build it."""
    try:
        return importlib.import_module("._rcnav", __name__)
    except ModuleNotFoundError as e:
        if e.name != f"{__name__}._rcnav":
            raise
        raise ImportError(
            "the rcnav engine extension (rcnav._rcnav) is not built: rcnav.Client works without "
            "it, the engine names need it; build it with CMake (see docs/python.md)",
            name=f"{__name__}._rcnav") from e
    except ImportError as e:  # built, but it cannot be loaded (a missing library, another Python)
        raise ImportError(f"the rcnav engine extension (rcnav._rcnav) cannot be loaded: {e}; "
                          "rebuild it for this Python (see docs/python.md)",
                          name=f"{__name__}._rcnav") from e


def __getattr__(name: str) -> Any:
    """Resolves the engine names on first use (PEP 562); they need the compiled extension."""
    if name in _ENGINE_NAMES:
        ext = _engine()
        home = _ENGINE_HOMES.get(name)
        if home == name:
            value = importlib.import_module(f".{home}", __name__)
        else:
            value = getattr(importlib.import_module(f".{home}", __name__), name) if home else getattr(ext, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> List[str]:
    """The module's names, the engine's included (whether or not the extension is built)."""
    return sorted(set(globals()) | set(_ENGINE_NAMES))


__all__ = _CLIENT_NAMES + _ENGINE_NAMES
