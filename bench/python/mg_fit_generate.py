#!/usr/bin/python3
"""Issue 15's single benchmark, rcnav side: an ESN generator on Mackey-Glass with the rcnav Python
package, fitted teacher-forced on 10,000 steps and run free for 1,000 (bench/python_peers.sh runs
it beside bench/python/rpy_fit_generate.py, the same with ReservoirPy 0.4.2).

    PYTHONPATH=BUILD/python /usr/bin/python3 bench/python/mg_fit_generate.py \
        [--repeats R] [--save-series FILE.npy] [--size N] [--sr RHO] [--lr A] [--ridge LAMBDA]
        [--train T] [--steps S] [--warmup W] [--threads K] [--precision double|float]

The series: rcnav.datasets.mackey_glass(length=11100, seed=1), column x (--save-series writes it,
so the ReservoirPy side reads the same numbers). Each repetition, timed with perf_counter:

    esn = rcnav.ESN(size=500, spectral_radius=1.1, leak_rate=0.5, feedback=True, ridge=1e-6, seed=1)
    esn.fit(None, y[:10000], warmup=100)   # teacher forced: step t is fed y[t-1], predicts y[t]
    dream = esn.generate(1000)             # free run from the end of the training rows: y[10000:11000]

(a new model each time: the reservoir's build, spectral radius included, is in the timed
region, as ReservoirPy builds its matrices in its first fit). The other reservoir fields are the
engine's defaults: 10 % uniform W, ternary feedback weights ±0.4 on 40 % of the units, no bias,
tanh; readout on [x, 1] with the bias unpenalised. Prints the median and every repetition's
seconds (total, build, fit, generate), the NMSE of the dream against the true continuation
(over 1000 steps and the first 200) and one JSON line {"result": ...} for the driver.
"""
import argparse, json, os, statistics, sys, time

t_start = time.perf_counter()
import numpy as np

from fit_generate_workload import add_workload_args
import rcnav

t_import = time.perf_counter() - t_start


def nmse(pred, want):
    return float(np.mean((pred - want) ** 2) / np.var(want))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--save-series")
    add_workload_args(ap)
    ap.add_argument("--threads", type=int, default=None, help="engine threads (default: all cores)")
    ap.add_argument("--precision", choices=["double", "float"], default="double")
    a = ap.parse_args()
    if a.repeats < 1:
        raise SystemExit("mg_fit_generate: --repeats must be >= 1")

    length = a.train + a.steps + 100
    y = rcnav.datasets.mackey_glass(length=length, seed=1).columns["x"]
    if a.save_series:
        np.save(a.save_series, y)
    train, truth = y[: a.train], y[a.train : a.train + a.steps]

    rows = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        esn = rcnav.ESN(size=a.size, spectral_radius=a.sr, leak_rate=a.lr, feedback=True, ridge=a.ridge, seed=1,
                        precision=a.precision, threads=a.threads)
        t1 = time.perf_counter()
        esn.fit(None, train, warmup=a.warmup)
        t2 = time.perf_counter()
        dream = esn.generate(a.steps)
        t3 = time.perf_counter()
        rows.append({"total": t3 - t0, "build": t1 - t0, "fit": t2 - t1, "generate": t3 - t2})

    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    res = {"program": "rcnav", "size": a.size, "train": a.train, "steps": a.steps, "repeats": a.repeats,
           "median_s": med, "total_s": [r["total"] for r in rows], "import_s": t_import,
           "nmse": nmse(dream[:, 0], truth), "nmse_200": nmse(dream[:200, 0], truth[:200]),
           "train_nmse": esn.info.get("train_nmse")}
    print("rcnav (%s): N = %d, fit on %d steps + generate %d, %d repetitions"
          % (os.path.dirname(rcnav.__file__), a.size, a.train, a.steps, a.repeats))
    print("  median %.4f s (build %.4f, fit %.4f, generate %.4f); each: %s"
          % (med["total"], med["build"], med["fit"], med["generate"], " ".join("%.4f" % r["total"] for r in rows)))
    print("  dream NMSE %.4g over %d steps, %.4g over the first 200; import %.2f s" % (res["nmse"], a.steps, res["nmse_200"], t_import))
    print(json.dumps({"result": res}), flush=True)


if __name__ == "__main__":
    sys.exit(main())
