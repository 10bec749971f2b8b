"""What the two Python peers of the reference sweep (bench/peers_sweep.sh) share: the sweep's
spec (a JSON file the script writes once for all three programs), the Mackey-Glass series read
from the rcnav dataset file, the fold segments, the NMSE and the summary printed at the end.

The spec (every key required):
  data            path of the dataset file (DATA_DIR/datasets/<id>.npz: a table, one column x)
  size, connectivity, p_feedback   N, the fraction of non-zeros per row of W, P(+s) = P(-s) of Wfb
  train_end, washout, folds        training rows [0, train_end), 3 contiguous fold segments, each
                                   its own run from x = 0 with its own washout (as rcnav's train job)
  test_begin, test_end, warmup, horizon
                                   test rows; warm-up teacher-forced steps; free-run steps scored
  lambdas         the ridge λ candidates
  grid            {"spectral_radius": [...], "leak_rate": [...], "feedback_weights.scale": [...]}
  seed, seeds     the trials of a point use seeds seed .. seed + seeds - 1

Time indexing is rcnav's (engine/include/rcnav/esn/reservoir.h): step t computes x(t+1) from x(t)
and y(t), the readout maps z(t) = [x(t+1); 1] to yhat(t+1).
"""
import itertools, json, statistics
import numpy as np

GRID_KEYS = ("spectral_radius", "leak_rate", "feedback_weights.scale")


def load_spec(path):
    spec = json.load(open(path))
    table = np.load(spec["data"])
    cols = json.loads(bytes(table["meta"]))["columns"]
    y = np.ascontiguousarray(table["values"][:, cols.index("x")], dtype=np.float64)
    return spec, y


def points(spec):
    """Every grid point as a dict, spectral radius fastest (rcnav's order: keys sorted, last fastest)."""
    keys = sorted(GRID_KEYS)
    return [dict(zip(keys, v)) for v in itertools.product(*(spec["grid"][k] for k in keys))]


def trials(spec):
    """(point index, point, seed) for every trial."""
    return [(p, pt, spec["seed"] + s) for p, pt in enumerate(points(spec)) for s in range(spec["seeds"])]


def segments(spec):
    """The fold segments [b, e) of training steps (rcnav's training_runs: (T-1) f / k)."""
    T, k = spec["train_end"], spec["folds"]
    return [((T - 1) * f // k, (T - 1) * (f + 1) // k) for f in range(k)]


def nmse(pred, want):
    return float(np.mean((pred - want) ** 2) / np.var(want))


def summarise(name, spec, results, timings):
    """results: dicts {point, params, seed, lambda, one_step_nmse, free_run_nmse}. Prints the best
    point by the mean one-step NMSE over seeds (the sweep's ranking score), the best by free run,
    the medians over trials, and one JSON line {"summary": ...} for the script."""
    by_point = {}
    for r in results:
        by_point.setdefault(r["point"], []).append(r)

    def mean(rs, key):
        v = [r[key] for r in rs]
        return float(np.mean(v)) if all(np.isfinite(v)) else float("inf")

    def best(key):
        p = min(sorted(by_point), key=lambda q: mean(by_point[q], key))
        rs = by_point[p]
        return {"params": rs[0]["params"], "one_step_nmse": mean(rs, "one_step_nmse"),
                "free_run_nmse": mean(rs, "free_run_nmse"),
                "free_run_nmse_std": float(np.std([r["free_run_nmse"] for r in rs], ddof=1)) if len(rs) > 1 else 0.0,
                "one_step_nmse_std": float(np.std([r["one_step_nmse"] for r in rs], ddof=1)) if len(rs) > 1 else 0.0}

    med = lambda key: float(statistics.median(r[key] for r in results))
    s = {"program": name, "trials": len(results), "points": len(by_point),
         "best_one_step": best("one_step_nmse"), "best_free_run": best("free_run_nmse"),
         "median_one_step_nmse": med("one_step_nmse"), "median_free_run_nmse": med("free_run_nmse"),
         "median_lambda": med("lambda"), "timings_s": {k: round(v, 3) for k, v in timings.items()}}
    b = s["best_one_step"]
    print("%s: %d trials in %.2f s (%s)" % (name, len(results), timings.get("total", 0.0),
          ", ".join("%s %.2f" % (k, v) for k, v in timings.items() if k != "total")))
    print("  best by one-step NMSE: %s  one-step %.3g ± %.2g, free-run %.3g ± %.2g"
          % (json.dumps(b["params"]), b["one_step_nmse"], b["one_step_nmse_std"], b["free_run_nmse"], b["free_run_nmse_std"]))
    f = s["best_free_run"]
    print("  best by free-run NMSE: %s  free-run %.3g ± %.2g" % (json.dumps(f["params"]), f["free_run_nmse"], f["free_run_nmse_std"]))
    print("  medians over trials: one-step NMSE %.3g, free-run NMSE %.3g, λ %.2g"
          % (s["median_one_step_nmse"], s["median_free_run_nmse"], s["median_lambda"]))
    print(json.dumps({"summary": s}), flush=True)
    return s
