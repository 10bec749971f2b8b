"""rcnav.sweep: hyperparameter sweeps on the engine, batched in C++ with the GIL released.

A sweep here is the job service's sweep job (docs/server.md, "sweep") run in this process on a
temporary data directory: the same trials, batching, scores and numbers as ``rcnav sweep`` or
``POST /v1/jobs`` on the same data.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _rcnav
from .datasets import Dataset
from .esn import ESN, _as_2d, _count, _threads, dumps
from .errors import ConfigError

__all__ = ["sweep", "Leaderboard"]


class Leaderboard:
    """A sweep's result.

    Attributes:
        array: one row per point, best first — a numpy structured array with fields ``rank``,
            ``point``, one per parameter (float64, or a string for a law), ``<score>_mean`` and
            ``<score>_std`` per score (NaN where the mean was not finite), ``wall_seconds``.
        best: {"params", "score", <score>: its mean, "model": the best point's first seed, an
            :class:`rcnav.ESN`} or None when no point had a finite score.
        scores, parameters: the names.
        result: the whole result document (as the job service returns it).
    """

    def __init__(self, result: Dict[str, Any], best_model: Optional[ESN]) -> None:
        self.result = result
        m = result["metrics"]
        self.scores: List[str] = list(m["scores"])
        self.parameters: List[str] = list(m["parameters"])
        board = result["leaderboard"]
        fields: List[Tuple[str, Any]] = [("rank", "i8"), ("point", "i8")]
        for p in self.parameters:
            string = any(isinstance(e["params"][p], str) for e in board)
            fields.append((p, "U32" if string else "f8"))
        for s in self.scores:
            fields += [(s + "_mean", "f8"), (s + "_std", "f8")]
        fields.append(("wall_seconds", "f8"))
        a = np.zeros(len(board), dtype=fields)
        nan = float("nan")
        for i, e in enumerate(board):
            row: List[Any] = [e["rank"], e["point"]] + [e["params"][p] for p in self.parameters]
            for s in self.scores:
                st = e["metrics"][s]
                row += [nan if st["mean"] is None else st["mean"], nan if st["std"] is None else st["std"]]
            row.append(e["cost"]["wall_seconds"])
            a[i] = tuple(row)
        self.array = a
        b = m.get("best")
        self.best: Optional[Dict[str, Any]] = None
        if b:
            self.best = dict(b)
            self.best["model"] = best_model

    def __len__(self) -> int:
        return len(self.array)

    def __getitem__(self, key: Any) -> Any:
        return self.array[key]

    def to_pandas(self) -> Any:
        """The leaderboard as a pandas DataFrame (pandas must be importable)."""
        try:
            import pandas as pd  # optional dependency
        except ImportError:
            raise ImportError("Leaderboard.to_pandas needs pandas (Debian: python3-pandas); "
                              "Leaderboard.array is the same table as a numpy structured array") from None

        return pd.DataFrame.from_records(self.array)

    def __repr__(self) -> str:
        lines = ["rank  " + "  ".join(f"{s:>24}" for s in self.scores) + "  parameters"]
        for r in self.array[:10]:
            cells = "  ".join(f"{r[s + '_mean']:>11.4g} ± {r[s + '_std']:<10.3g}" for s in self.scores)
            params = ", ".join(f"{p}={r[p]}" for p in self.parameters)
            lines.append(f"{r['rank']:>4}  {cells}  {params}")
        if len(self.array) > 10:
            lines.append(f"... {len(self.array)} points")
        return "\n".join(lines)


def _table(data: Any, train: Union[int, float], inputs: Optional[List[str]], outputs: Optional[List[str]]
           ) -> Tuple[List[str], np.ndarray, List[str], List[str], Dict[str, Any], str]:
    """(columns, values, inputs, outputs, rows of the request, task json) of the data."""
    if isinstance(data, Dataset):
        ins = list(data.inputs if inputs is None else inputs)
        outs = list(data.outputs if outputs is None else outputs)
        for n in ins + outs:
            if n not in data.columns:
                raise ConfigError(f"inputs/outputs: the dataset has no column {n!r} (it has {list(data.columns)})")
        names = list(dict.fromkeys(ins + outs))
        values = data.array(names)
        rows = data.rows
        n = int(round(train * rows)) if isinstance(train, float) else int(train)
        if not 0 < n < rows:
            raise ConfigError(f"train: must leave rows on both sides of the split, got {n} of {rows}")
        return names, values, ins, outs, {"end": n, "test_begin": n, "test_end": rows}, json.dumps(data.task)
    if inputs is not None or outputs is not None:
        raise ConfigError("inputs/outputs: name a Dataset's columns; (X, Y) arrays are inputs and outputs already")
    if isinstance(data, (tuple, list)) and len(data) == 2:
        X = None if data[0] is None else _as_2d(data[0], "data[0] (X)")
        Y = _as_2d(data[1], "data[1] (Y)")
        T = Y.shape[0]
        if X is not None and X.shape[0] != T:
            raise ConfigError(f"data: X has {X.shape[0]} rows, Y has {T}")
        n = int(round(train * T)) if isinstance(train, float) else int(train)
        if not 0 < n < T:
            raise ConfigError(f"train: must leave rows on both sides of the split, got {n} of {T}")
        # row t holds X[t] and Y[t-1]: the engine's step t reads u(t) and y(t) and predicts row t + 1's
        # y, so Y[t] is the target of X[t] (the ESN's alignment); rows: T + 1
        I = 0 if X is None else X.shape[1]
        values = np.zeros((T + 1, I + Y.shape[1]))
        if X is not None:
            values[:T, :I] = X
        values[1:, I:] = Y
        inputs = [f"u{i}" for i in range(I)]
        outputs = [f"y{o}" for o in range(Y.shape[1])]
        return inputs + outputs, values, inputs, outputs, {"end": n + 1, "test_begin": n, "test_end": T + 1}, ""
    raise ConfigError("data: must be an rcnav.datasets.Dataset or a pair (X, Y) of arrays (X may be None)")


# the sweep job's request fields -> this function's arguments (the names the user typed)
_ARGUMENTS = {"grid": "space", "scores": "metrics", "washout": "warmup", "warmup": "test_warmup",
              "end": "train", "test_begin": "train", "test_end": "train", "begin": "train"}


def _renamed(e: ConfigError) -> ConfigError:
    """The engine's error about a request field, naming the argument of sweep() it came from
    (``grid.leak_rate`` -> ``space.leak_rate``, ``washout`` -> ``warmup``); .field is renamed too."""
    field = getattr(e, "field", "") or ""
    head, sep, rest = field.partition(".")
    bracket = head.find("[")
    key = head if bracket < 0 else head[:bracket]
    if key not in _ARGUMENTS:
        return e
    new_field = _ARGUMENTS[key] + head[len(key):] + sep + rest
    text = str(e)
    if text.startswith(field):
        text = new_field + text[len(field):]
    return ConfigError(text, field=new_field, code=getattr(e, "code", "invalid_argument"))


def sweep(space: Dict[str, Any], data: Any, metrics: Sequence[str] = ("one_step_nmse",), seeds: int = 3,
          reservoir: Optional[Dict[str, Any]] = None, readout: Optional[Dict[str, Any]] = None,
          warmup: int = 100, test_warmup: int = 100, horizon: int = 0, train: Union[int, float] = 0.8,
          search: str = "grid", samples: Optional[int] = None, search_seed: Optional[int] = None,
          batch_points: int = 0, progress: Optional[Callable[[str, float], None]] = None,
          inputs: Optional[List[str]] = None, outputs: Optional[List[str]] = None,
          threads: Optional[int] = None) -> Leaderboard:
    """Runs every point of ``space`` x ``seeds`` replicate seeds and ranks them by the first metric.

    space: field -> list of values, a range ``{"from", "to", "num", "log"}``, or a list of names
        for a law (the sweep job's ``grid``: ``size``, ``spectral_radius``, ``leak_rate``,
        ``connectivity``, ``bias``, ``bias_scale``, ``state_noise``, ``input.scale``,
        ``feedback_weights.scale``, ``input.kind``, ``feedback_weights.kind``, ``distribution``,
        ``activation``, ``readout.ridge.lambda``).
    data: a :class:`rcnav.datasets.Dataset` (its roles, or ``inputs`` / ``outputs`` naming its
        columns, e.g. ``inputs=[]`` for a generator; the rows as the job service reads them) or
        ``(X, Y)`` arrays (X may be None) aligned as :class:`rcnav.ESN` aligns them.
    metrics: ``one_step_nmse``, ``free_run_nmse``, ``free_run_valid_time`` (the first ranks).
    reservoir / readout: the base blocks (the job's JSON; readout default: the engine's, λ by
        3-fold CV over 10 values). warmup: the training washout; test_warmup: teacher-forced test
        rows not scored; horizon: free-run steps scored (0: to the end). train: rows (int) or the
        fraction (float) of the data for training, the rest for the test.
    search: ``"grid"`` or ``"random"`` (with ``samples`` and ``search_seed``).
    progress: called as progress(stage, fraction) while it runs; Ctrl-C stops the sweep.
    Returns a :class:`Leaderboard`; results are the same for any ``threads``.
    """
    if isinstance(metrics, str):
        metrics = [metrics]
    columns, values, inputs, outputs, rows, task = _table(data, train, inputs, outputs)
    n_train = rows["end"] - rows.get("begin", 0)
    n_test = rows["test_end"] - rows["test_begin"]
    warmup = _count(warmup, "warmup", 0, max(n_train - 2, 0))
    test_warmup = _count(test_warmup, "test_warmup", 0, max(n_test - 2, 0))
    req: Dict[str, Any] = {"kind": "sweep", "inputs": inputs, "outputs": outputs, "reservoir": dict(reservoir or {}),
                           "washout": int(warmup), "grid": space, "seeds": int(seeds), "scores": list(metrics),
                           "warmup": int(test_warmup), "search": search}
    req.update(rows)
    if readout is not None:
        req["readout"] = readout
    if horizon:
        req["horizon"] = int(horizon)
    if samples is not None:
        req["samples"] = int(samples)
    if search_seed is not None:
        req["search_seed"] = int(search_seed)
    if batch_points:
        req["batch_points"] = int(batch_points)
    try:
        text, best = _rcnav.sweep(dumps(req), columns, values, inputs, outputs, task, progress, _threads(threads))
    except ConfigError as e:
        raise _renamed(e) from None
    return Leaderboard(json.loads(text), None if best is None else ESN._wrap(best, _threads(threads)))
