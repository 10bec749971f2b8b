#!/usr/bin/python3
"""Issue 15's single benchmark with ReservoirPy 0.4.2: the same Mackey-Glass generator as
bench/python/mg_fit_generate.py, written the way a ReservoirPy user writes a generative ESN
(bench/python_peers.sh runs the two alternately; nothing of ReservoirPy is in the project).

    PYTHONPATH=PEERS/drivers/compat04:PEERS/drivers:UNPACKED /usr/bin/python3 \
        bench/python/rpy_fit_generate.py SERIES.npy [--repeats R] [--gen run|step] [--size N]
        [--sr RHO] [--lr A] [--ridge LAMBDA] [--train T] [--steps S] [--warmup W]

(UNPACKED holds reservoirpy/ and joblib/ from the peers' tarballs; compat04 loads the peers' shim
that lets 0.4.2 run on Debian 12's numpy 1.24 / scipy 1.10, see the peers' README.)
SERIES.npy: the series mg_fit_generate.py --save-series wrote (rcnav's Mackey-Glass, seed 1).

Each repetition, timed with perf_counter (a new model each time; the library builds W, scaled to
the spectral radius with scipy's eigs, and Win in the first fit):

    res = Reservoir(units=500, sr=1.1, lr=0.5, W=uniform(degree=50, direction="in"),
                    input_scaling=0.4, input_connectivity=0.4, bias=0, seed=...)
    readout = Ridge(ridge=1e-6)
    model = (res >> readout) & (res << readout)        # the readout's output fed back (delay 1)
    model.fit(np.zeros((10000, 0)), y[:10000], warmup=100)   # teacher forced through the feedback
    dream = model.run(iters=1000)                      # free run, the prediction fed back each step

--gen step generates with a Python loop of model.step() instead (the tutorials' loop), the same
numbers. The laws match rcnav's defaults: W with 50 U(-1, 1) non-zeros per row (rcnav: 10 %
uniform), the fed-back y through Win = ±0.4 on 40 % of the units (0.4.2 has no separate Wfb: with
no inputs Win is the feedback matrix; rcnav draws ±0.4 each with probability 0.2, here the count
of non-zeros is exact), x <- (1 - a) x + a tanh(W x + Win y), Ridge with a fitted bias (it centres
the data: the bias unpenalised, as rcnav's). The random matrices differ (different generators),
so the dreams differ after the first steps of a chaotic series; the NMSE is printed to show both
generate Mackey-Glass.
"""
import argparse, json, os, statistics, sys, time

t_start = time.perf_counter()
import numpy as np

from fit_generate_workload import add_workload_args

try:  # the peers' compat shim (Debian 12's numpy has no Generator.spawn): a seed generator that has it
    import rpy04_compat

    seed_of = rpy04_compat.rng
except ImportError:  # a numpy / scipy new enough for 0.4.2 itself
    seed_of = int
import reservoirpy
from reservoirpy.mat_gen import uniform
from reservoirpy.nodes import Reservoir, Ridge

t_import = time.perf_counter() - t_start


def nmse(pred, want):
    return float(np.mean((pred - want) ** 2) / np.var(want))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("series")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--gen", choices=["run", "step"], default="run")
    add_workload_args(ap)
    a = ap.parse_args()
    if a.repeats < 1:
        raise SystemExit("rpy_fit_generate: --repeats must be >= 1")
    y = np.load(a.series).reshape(-1, 1)
    if len(y) < a.train + a.steps:
        raise SystemExit(f"rpy_fit_generate: {a.series} has {len(y)} rows, need {a.train + a.steps}")
    train, truth = np.ascontiguousarray(y[: a.train]), y[a.train : a.train + a.steps]

    rows = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        res = Reservoir(units=a.size, sr=a.sr, lr=a.lr, W=uniform(degree=max(1, round(0.1 * a.size)), direction="in"),
                        input_scaling=0.4, input_connectivity=0.4, bias=0.0, seed=seed_of(1))
        readout = Ridge(ridge=a.ridge)
        model = (res >> readout) & (res << readout)
        t1 = time.perf_counter()
        model.fit(np.zeros((a.train, 0)), train, warmup=a.warmup)
        t2 = time.perf_counter()
        if a.gen == "run":
            dream = model.run(iters=a.steps)
        else:
            dream = np.empty((a.steps, 1))
            for i in range(a.steps):
                dream[i] = model.step()
        t3 = time.perf_counter()
        rows.append({"total": t3 - t0, "build": t1 - t0, "fit": t2 - t1, "generate": t3 - t2})

    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    res_ = {"program": "reservoirpy_" + reservoirpy.__version__, "gen": a.gen, "size": a.size, "train": a.train,
            "steps": a.steps, "repeats": a.repeats, "median_s": med, "total_s": [r["total"] for r in rows],
            "import_s": t_import, "nmse": nmse(dream[:, 0], truth[:, 0]), "nmse_200": nmse(dream[:200, 0], truth[:200, 0])}
    print("ReservoirPy %s (%s): N = %d, fit on %d steps + generate %d, %d repetitions"
          % (reservoirpy.__version__, os.path.dirname(reservoirpy.__file__), a.size, a.train, a.steps, a.repeats))
    print("  median %.4f s (build %.4f, fit %.4f, generate %.4f with model.%s); each: %s"
          % (med["total"], med["build"], med["fit"], med["generate"], a.gen, " ".join("%.4f" % r["total"] for r in rows)))
    print("  dream NMSE %.4g over %d steps, %.4g over the first 200; import %.2f s" % (res_["nmse"], a.steps, res_["nmse_200"], t_import))
    print(json.dumps({"result": res_}), flush=True)


if __name__ == "__main__":
    sys.exit(main())
