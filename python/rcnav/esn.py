"""rcnav.ESN: an Echo State Network on rcnav's C++ engine, for numpy arrays.

Time alignment: ``Y[t]`` is the target of step ``t``. Step ``t`` reads the input ``X[t]`` and,
with ``feedback=True``, the output of the previous step ``Y[t-1]`` (0 before the first row) when
teacher-forced, or the model's own previous prediction when it runs free. ``fit(X, Y)``,
``run(X, Y)`` (teacher forcing) and ``run(X)`` / ``generate(n)`` (free run) all follow it.

Parameter names and defaults are the JSON configs' (``reservoir`` and ``readout`` blocks of a
train job, docs/server.md): the engine reads them, so the defaults live in one place
(``rcnav.ESN().params`` shows them).
"""

from __future__ import annotations

import copy
import json
import math
import numbers
import os
import tempfile
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _rcnav
from .errors import ConfigError

ArrayLike = Union[np.ndarray, Sequence[Sequence[float]]]
Data = Union[None, ArrayLike, List[ArrayLike]]

# flat Python names for nested reservoir fields (the sweep's field names with "_" for ".")
_ALIASES = {"input_scale": ("input", "scale"), "input_scaling": ("input", "scale"),
            "input_kind": ("input", "kind"), "feedback_scale": ("feedback_weights", "scale"),
            "feedback_kind": ("feedback_weights", "kind")}
_READOUT_KEYS = ("precision", "features", "ridge", "cv", "free_run_steps", "free_run_training")


def _threads(threads: Optional[int]) -> int:
    if threads is None:
        return 0
    if not isinstance(threads, numbers.Integral) or threads < 1:
        raise ConfigError(f"threads: must be a whole number >= 1 (or None: all cores), got {threads!r}")
    return int(threads)


def _count(v: Any, name: str, lo: int, hi: int) -> int:
    """A whole number in [lo, hi], or ConfigError naming it."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise ConfigError(f"{name}: must be a whole number, got {v!r}")
    if not lo <= int(v) <= hi:
        raise ConfigError(f"{name}: must be in [{lo}, {hi}], got {int(v)}")
    return int(v)


def _plain(v: Any, path: str) -> Any:
    """JSON-ready copy of a config value: numpy scalars and arrays as Python numbers and lists;
    NaN or infinity is a ConfigError naming the field."""
    if isinstance(v, dict):
        return {k: _plain(x, f"{path}.{k}" if path else str(k)) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x, f"{path}[{i}]") for i, x in enumerate(list(v))]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"{path}: must be finite, got {v}")
    return v


def dumps(v: Any, path: str = "") -> str:
    """The engine's JSON of a config value (see _plain)."""
    return json.dumps(_plain(v, path))


def _as_2d(a: Any, name: str) -> np.ndarray:
    """A 2-D C-contiguous array without a copy when it already is one, float64 or float32 (1-D ->
    one column, a view); any other array is converted to float64 once. The engine reads it in
    place."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiub":
        raise ConfigError(f"{name}: must be a numeric array, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ConfigError(f"{name}: must be 1-D or 2-D (rows x columns), got {arr.ndim}-D")
    if arr.dtype not in (np.float64, np.float32) or not arr.dtype.isnative or not arr.flags.c_contiguous:
        arr = np.ascontiguousarray(arr, dtype=np.float64)
    return arr


def _out_dtype(dtype: Any) -> int:
    """The engine's code of an output dtype: -1 (None: that of the data), 0 float64, 1 float32."""
    if dtype is None:
        return -1
    try:
        d = np.dtype(dtype)
    except TypeError:
        raise ConfigError(f"dtype: must be float64 or float32 (or None), got {dtype!r}") from None
    if d not in (np.float64, np.float32):
        raise ConfigError(f"dtype: must be float64 or float32 (or None), got {d}")
    return 0 if d == np.float64 else 1


def _is_list_of_arrays(d: Any) -> bool:
    """A batch of sequences (a list of arrays, as ReservoirPy takes them), not one nested list."""
    return isinstance(d, (list, tuple)) and len(d) > 0 and all(isinstance(s, np.ndarray) for s in d)


def _sequences(d: Data, name: str) -> List[np.ndarray]:
    if d is None:
        return []
    if _is_list_of_arrays(d):
        return [_as_2d(s, f"{name}[{i}]") for i, s in enumerate(d)]
    return [_as_2d(d, name)]


def reservoir_json(**kw: Any) -> Dict[str, Any]:
    """The reservoir block of a config from keyword arguments (aliases such as ``input_scale``
    become their nested field); unknown names are left for the engine to refuse."""
    res: Dict[str, Any] = {}
    for k, v in kw.items():  # nested blocks first, then the flat aliases into them
        if v is not None and k not in _ALIASES:
            res[k] = copy.deepcopy(v)
    for k, v in kw.items():
        if v is not None and k in _ALIASES:
            a, b = _ALIASES[k]
            if not isinstance(res.setdefault(a, {}), dict):
                raise ConfigError(f"reservoir.{a}: must be an object to take {k}")
            res[a][b] = v
    return res


class ESN:
    """An Echo State Network: a sparse random reservoir and a ridge readout, fitted and run by
    rcnav's C++ engine (the same numbers as the job service's train, evaluate and dream jobs).

    Keyword arguments are the reservoir's JSON fields — ``size`` [400], ``spectral_radius``
    [0.9], ``leak_rate`` [1.0], ``connectivity`` [0.1], ``distribution``, ``bias``,
    ``bias_scale``, ``state_noise`` (training only), ``activation``, ``feedback`` [False],
    ``input`` / ``feedback_weights`` (``{"kind", "scale", "p_minus", "p_plus"}``; or the flat
    ``input_scale`` / ``feedback_scale``), ``seed`` [1] — and the readout's: ``ridge`` (a λ, or
    ``{"lambda", "penalise_bias", "backend"}``), ``cv`` (``{"lambdas" | "lambda_min",
    "lambda_max", "lambda_count", "folds"}``: λ by k-fold CV; None [the default]: the fixed λ),
    ``features`` (``{"state", "input", "output", "bias"}``), ``precision`` (``"double"`` |
    ``"float"``). ``threads``: the engine's threads (None: all cores; results do not depend on it).
    A bad value raises :class:`rcnav.ConfigError` (a ``ValueError``) naming the field.
    """

    def __init__(self, threads: Optional[int] = None, **kw: Any) -> None:
        readout: Dict[str, Any] = {}
        for k in _READOUT_KEYS:
            if k in kw:
                readout[k] = kw.pop(k)
        if isinstance(readout.get("ridge"), (int, float)):
            readout["ridge"] = {"lambda": float(readout["ridge"])}
        readout.setdefault("cv", None)
        self._threads = _threads(threads)
        self._engine = _rcnav.Engine(dumps(reservoir_json(**kw), "reservoir"), dumps(readout, "readout"), self._threads)
        self.info: Dict[str, Any] = {}

    @classmethod
    def _wrap(cls, engine: Any, threads: int) -> "ESN":
        self = cls.__new__(cls)
        self._threads = threads
        self._engine = engine
        self.info = {}
        return self

    # ---- what it is ----------------------------------------------------------------------
    @property
    def params(self) -> Dict[str, Any]:
        """The reservoir's canonical parameters (every field, defaults included)."""
        return json.loads(self._engine.reservoir_json())

    @property
    def readout(self) -> Dict[str, Any]:
        """The readout options (canonical)."""
        return json.loads(self._engine.readout_json())

    @property
    def fitted(self) -> bool:
        """Whether fit() (or rcnav.load) gave it a readout."""
        return bool(self._engine.fitted)

    @property
    def w_out(self) -> np.ndarray:
        """The readout weights, outputs x features."""
        return self._engine.w_out()

    # ---- training and running ------------------------------------------------------------
    def fit(self, X: Data, Y: Union[ArrayLike, List[ArrayLike]], warmup: int = 0,
            ridge: Optional[float] = None, cv: Optional[Dict[str, Any]] = None) -> "ESN":
        """Fits the readout by ridge regression on the teacher-forced states.

        X: inputs, rows x inputs (or a list of sequences; None: no inputs, e.g. a generator with
        ``feedback=True``). Y: targets, rows x outputs (or a list). ``warmup``: leading rows of
        each sequence whose states are not used (the washout). ``ridge`` / ``cv`` override the
        constructor's readout for this fit. Each sequence starts from the zero state. Afterwards
        the state is the one at the end of the last sequence, so ``generate`` continues it.
        """
        override = ""
        if ridge is not None and cv is not None:
            raise ConfigError("ridge, cv: give one (a fixed λ, or λ chosen by cross-validation)")
        if ridge is not None or cv is not None:  # for this fit only
            r = self.readout
            if ridge is not None:
                r["ridge"]["lambda"] = ridge
                r["cv"] = None
            else:
                r["cv"] = cv
            override = dumps(r, "readout")
        warmup = _count(warmup, "warmup", 0, 2**31 - 2)
        ys = _sequences(Y, "Y")
        xs = _sequences(X, "X")
        self.info = dict(self._engine.fit(xs, ys, warmup, override))
        return self

    def run(self, X: Data = None, Y: Optional[Union[ArrayLike, List[ArrayLike]]] = None, steps: int = 0,
            reset: bool = False, dtype: Any = None) -> Union[np.ndarray, List[np.ndarray]]:
        """Predictions, rows x outputs (``pred[t]`` is the model's ``Y[t]``).

        With Y: teacher forcing (the fed-back output of step t is ``Y[t-1]``); without: a free run
        (its own predictions fed back), over the rows of X, or ``steps`` rows without inputs. A
        single sequence continues from the current state (``reset=True``: from zero) and leaves
        the state at its end; a list of sequences runs each from the zero state, all in one
        batched call, and returns a list.

        ``dtype``: of the predictions, ``np.float64`` or ``np.float32`` (None: float32 when the data
        — Y when given, else X — is float32, else float64). The engine computes in double (or in
        the fit's ``precision``) and writes the predictions straight into the arrays returned.
        """
        many = _is_list_of_arrays(Y if Y is not None else X)
        ys = _sequences(Y, "Y") if Y is not None else []
        xs = _sequences(X, "X")
        steps = _count(steps, "steps", 0, 100_000_000)
        out_dtype = _out_dtype(dtype)
        if reset:
            self._engine.reset()
        out = self._engine.run(xs, ys, steps, not many, out_dtype)
        return out if many else out[0]

    def generate(self, n_steps: int, warmup: Optional[ArrayLike] = None, inputs: Optional[ArrayLike] = None,
                 warmup_inputs: Optional[ArrayLike] = None, reset: bool = False, dtype: Any = None) -> np.ndarray:
        """The "dream": ``n_steps`` outputs of a free run, rows x outputs.

        ``warmup``: outputs to teacher-force first (rows x outputs, with ``warmup_inputs`` when the
        model has inputs), from the current state (``reset=True``: from zero); the free run then
        starts from there. ``inputs``: the inputs of the generated steps (n_steps x inputs) when the
        model has any. Without a warm-up it continues the current state (after fit: the end of the
        training data). ``dtype``: of the outputs (None: float32 when ``inputs``, else ``warmup``,
        is a float32 array, else float64).
        """
        n_steps = _count(n_steps, "n_steps", 1, 100_000_000)
        if dtype is None:
            given = inputs if inputs is not None else warmup
            dtype = np.float32 if isinstance(given, np.ndarray) and given.dtype == np.float32 else np.float64
        _out_dtype(dtype)
        if inputs is not None and np.asarray(inputs).shape[0] != n_steps:
            raise ConfigError(f"inputs: has {np.asarray(inputs).shape[0]} rows, n_steps is {n_steps} (one input row per generated step)")
        if warmup is not None and np.asarray(warmup).shape[0] == 0:
            raise ConfigError("warmup: has no rows (give None for no warm-up)")
        if reset:
            self._engine.reset()
        if warmup is not None:
            try:
                self.run(warmup_inputs, warmup)
            except ConfigError as e:  # name the arguments of this call
                raise ConfigError(str(e).replace("X", "warmup_inputs", 1).replace("Y", "warmup", 1)) from None
        return self.run(inputs, None, steps=0 if inputs is not None else n_steps, dtype=dtype)

    # ---- state ---------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """The reservoir state x (a copy)."""
        return self._engine.state()

    @state.setter
    def state(self, x: ArrayLike) -> None:
        """Sets x (N values). A model with feedback also needs the output it feeds back next:
        restore both with ``set_state(x, last_output)``."""
        self._engine.set_state(np.asarray(x, dtype=np.float64), None)

    @property
    def last_output(self) -> np.ndarray:
        """The output fed back at the next step (a copy): the last target of a teacher-forced call,
        the last prediction of a free one."""
        return self._engine.last_output()

    @last_output.setter
    def last_output(self, y: ArrayLike) -> None:
        self._engine.set_state(self.state, np.asarray(y, dtype=np.float64))

    def set_state(self, x: ArrayLike, last_output: Optional[ArrayLike] = None) -> "ESN":
        """Restores a snapshot: the state x and (for a model with feedback) the output fed back next
        (``snapshot = (esn.state, esn.last_output)``; ``esn.set_state(*snapshot)``)."""
        self._engine.set_state(np.asarray(x, dtype=np.float64),
                               None if last_output is None else np.asarray(last_output, dtype=np.float64))
        return self

    def reset(self) -> "ESN":
        """Zero state and zero fed-back output."""
        self._engine.reset()
        return self

    # ---- files ---------------------------------------------------------------------------
    def save(self, path: Union[str, os.PathLike]) -> None:
        """Writes the model directory (the server's model format, docs/model-format.md), with the
        current state."""
        try:
            self._engine.save(os.fspath(path))
        except ConfigError as e:
            raise OSError(f"cannot save the model to {os.fspath(path)!r}: {e}") from None

    # ---- pickling (multiprocessing, joblib, copy.deepcopy) -----------------------------------
    def __getstate__(self) -> Dict[str, Any]:
        """A fitted ESN pickles as its model directory's files (what ``save`` writes, the current
        state included) and its readout options (precision, CV grid, ridge options), an unfitted one
        as its parameters: the copy runs and refits exactly as the original."""
        state: Dict[str, Any] = {"threads": self._threads, "info": copy.deepcopy(self.info)}
        if self.fitted:
            with tempfile.TemporaryDirectory(prefix="rcnav-pickle-") as d:
                model = os.path.join(d, "model")
                self._engine.save(model)
                state["model_files"] = {name: open(os.path.join(model, name), "rb").read()
                                        for name in sorted(os.listdir(model))}
        else:
            params = self.params
            for k in ("inputs", "outputs"):
                params.pop(k, None)
            state["reservoir"] = json.dumps(params)
        state["readout"] = self._engine.readout_json()  # precision, CV grid, ...: not in the model files
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self._threads = int(state["threads"])
        self.info = state.get("info", {})
        if "model_files" in state:
            with tempfile.TemporaryDirectory(prefix="rcnav-pickle-") as d:
                model = os.path.join(d, "model")
                os.mkdir(model)
                for name, data in state["model_files"].items():
                    if os.path.basename(name) != name:
                        raise ConfigError(f"model_files: {name!r} is not a file name")
                    with open(os.path.join(model, name), "wb") as f:
                        f.write(data)
                self._engine = _rcnav.load(model, self._threads)
            if "readout" in state:
                self._engine.set_readout_options(state["readout"])
        else:
            self._engine = _rcnav.Engine(state["reservoir"], state["readout"], self._threads)

    def __repr__(self) -> str:
        p = self.params
        return (f"rcnav.ESN(size={p['size']}, spectral_radius={p['spectral_radius']}, leak_rate={p['leak_rate']}, "
                f"feedback={p['feedback']}, seed={p['seed']}, fitted={self.fitted})")


def load(path: Union[str, os.PathLike], threads: Optional[int] = None) -> ESN:
    """A model directory written by ESN.save or stored by the job service (models/<id>)."""
    try:
        engine = _rcnav.load(os.fspath(path), _threads(threads))
    except ConfigError as e:
        raise OSError(f"cannot load a model from {os.fspath(path)!r}: {e}") from None
    return ESN._wrap(engine, _threads(threads))
