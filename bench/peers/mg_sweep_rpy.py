#!/usr/bin/python3
"""The reference sweep (bench/peers_sweep.sh) with ReservoirPy 0.4.2, the way a careful
ReservoirPy user writes it: the library's Reservoir, Ridge and ESN (feedback) nodes.

    PYTHONPATH=PEERS/drivers/compat04:PEERS/drivers:UNPACKED /usr/bin/python3 \
        bench/peers/mg_sweep_rpy.py SPEC.json [--workers W] [--grams per-fit|once] [--out TRIALS.json]

(UNPACKED holds reservoirpy/ and joblib/ from the peers' tarballs; compat04 loads the peers'
shim that lets 0.4.2 run on Debian 12's numpy 1.24 / scipy 1.10, see the peers' README.)

Per trial:
  Reservoir(units=N, lr=a, sr=ρ, W=uniform(degree=round(connectivity N), direction="in"),
            input_scaling=s, input_connectivity=2p, bias=0)
        W: every row the same number of U(-1, 1) non-zeros, as rcnav's law, scaled by the library
        to ρ (scipy eigs, k = 1); 0.4.2 has no separate Wfb: the only input is the fed-back y, so
        Win (N x 1, the library's bernoulli: ±1 on a fraction 2p of the units, times s) is Wfb
        (rcnav draws each entry ±s with probability p: the same law, but the count of non-zeros
        is exact here). Equation (0.4.2's Reservoir._step): x <- (1 - a) x + a tanh(W x + Win y),
        the same as rcnav's.
  states once per trial by Reservoir.run: the 3 training fold segments as a list of series (the
        library runs each from the zero state), then the test rows teacher-forced (input y(t),
        state x(t+1)).
  ridge the library's Ridge (bias fitted, unpenalised: it centres the data) per λ and fold:
        Ridge(ridge=λ).fit(the other folds' states and targets y(t+1), warmup=washout), scored by
        one-step NMSE on the held-out fold (Ridge.run); λ minimises the mean over folds; refit
        on the 3 folds. --grams once: each fold's statistics once by Ridge.worker (XᵀX, XᵀY and
        the sums), solved per λ by Ridge.master (public methods of the library's ParallelNode;
        what a user who read Ridge's source could do, not its documented use).
  test  one-step NMSE of Ridge.run on the test states after the warm-up; then the free run with
        the library's generation loop: ESN(reservoir, readout, feedback=True), the reservoir's
        state set to the warm-up's, the feedback buffer to the true y at the warm-up's end,
        ESN.run(iters=horizon) (each step the readout's output is fed back).
Prints its timings (build, states, readout, test) and the summary (mg_sweep_common.summarise).
"""
import argparse, json, os, sys, time

t_start = time.perf_counter()
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np
from mg_sweep_common import load_spec, nmse, segments, summarise, trials

try:  # the peers' compat shim (Debian 12's numpy has no Generator.spawn): a seed generator that has it
    import rpy04_compat

    seed_of = rpy04_compat.rng
except ImportError:  # a numpy / scipy new enough for 0.4.2 itself
    seed_of = int
import reservoirpy
from reservoirpy import ESN
from reservoirpy.mat_gen import uniform
from reservoirpy.nodes import Reservoir, Ridge

t_import = time.perf_counter() - t_start


def trial(spec, y, pt, seed, tm, reuse_grams=False):
    a, wash, warm, hor = pt["leak_rate"], spec["washout"], spec["warmup"], spec["horizon"]
    tb, te = spec["test_begin"], spec["test_end"]
    n = spec["size"]
    t0 = time.perf_counter()
    res = Reservoir(units=n, lr=a, sr=pt["spectral_radius"],
                    W=uniform(degree=max(1, int(round(spec["connectivity"] * n))), direction="in"),
                    input_scaling=pt["feedback_weights.scale"], input_connectivity=2 * spec["p_feedback"],
                    bias=0.0, seed=seed_of(seed))
    res.initialize(np.zeros((1, 1)))  # builds W (scaled to ρ) and Win
    t1 = time.perf_counter()
    segs = segments(spec)
    Xs = res.run([y[b:e, None] for b, e in segs])  # teacher forced: input y(t), state x(t+1)
    Ys = [y[b + 1 : e + 1, None] for b, e in segs]
    test_steps = te - tb - 1
    res.reset()
    Xt = res.run(y[tb : tb + test_steps, None])
    t2 = time.perf_counter()
    lams = spec["lambdas"]
    score = np.zeros(len(lams))
    if reuse_grams:  # each fold's statistics once (Ridge.worker), solved per λ by Ridge.master
        stats = [Ridge().worker(X[wash:], Y[wash:]) for X, Y in zip(Xs, Ys)]
    for k in range(len(segs)):
        others = [j for j in range(len(segs)) if j != k]
        for i, lam in enumerate(lams):
            if reuse_grams:
                rd = Ridge(ridge=lam, input_dim=n, output_dim=1)
                rd.master(iter([stats[j] for j in others]))
            else:
                rd = Ridge(ridge=lam).fit([Xs[j] for j in others], [Ys[j] for j in others], warmup=wash)
            e2 = nmse(rd.run(Xs[k][wash:]), Ys[k][wash:])
            score[i] += e2 if np.isfinite(e2) else np.inf
    best = int(np.argmin(score))
    if reuse_grams:
        readout = Ridge(ridge=lams[best], input_dim=n, output_dim=1, name="readout")
        readout.master(iter(stats))
    else:
        readout = Ridge(ridge=lams[best], name="readout").fit(Xs, Ys, warmup=wash)
    t3 = time.perf_counter()
    one = nmse(readout.run(Xt[warm:]), y[tb + warm + 1 : tb + test_steps + 1, None])
    model = ESN(reservoir=res, readout=readout, feedback=True)
    model.initialize(np.zeros((1, 0)), np.zeros((1, 1)))
    res.state = {"out": Xt[warm - 1].copy()}  # x(warm-up end), teacher forced
    (edge,) = model.feedback_buffers
    model.feedback_buffers[edge] = np.array([[y[tb + warm]]])  # the first free step is fed the true y
    gen = model.run(iters=hor)
    free = nmse(gen, y[tb + warm + 1 : tb + warm + 1 + hor, None])
    t4 = time.perf_counter()
    for k, d in (("build", t1 - t0), ("states", t2 - t1), ("readout", t3 - t2), ("test", t4 - t3)):
        tm[k] = tm.get(k, 0.0) + d
    return {"lambda": lams[best], "one_step_nmse": one, "free_run_nmse": free}


def chunk(spec_path, items, reuse_grams=False):
    spec, y = load_spec(spec_path)
    tm, out = {}, []
    for p, pt, seed in items:
        out.append(dict(point=p, params=pt, seed=seed, **trial(spec, y, pt, seed, tm, reuse_grams)))
    return out, tm


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spec")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out")
    ap.add_argument("--grams", choices=["per-fit", "once"], default="per-fit",
                    help="per-fit: Ridge.fit per λ and fold (default); once: each fold's Ridge.worker "
                         "statistics once, Ridge.master per λ")
    a = ap.parse_args()
    once = a.grams == "once"
    spec, _ = load_spec(a.spec)
    if spec["warmup"] < 1 or spec["warmup"] + spec["horizon"] > spec["test_end"] - spec["test_begin"] - 1:
        raise SystemExit("mg_sweep_rpy: need 1 <= warmup and warmup + horizon <= test steps")
    items = trials(spec)
    if a.workers == 1:
        results, tm = chunk(a.spec, items, once)
    else:
        from joblib import Parallel, delayed
        parts = Parallel(n_jobs=a.workers, backend="loky")(
            delayed(chunk)(a.spec, items[i :: a.workers], once) for i in range(a.workers))
        results = sorted((r for part, _ in parts for r in part), key=lambda r: (r["point"], r["seed"]))
        tm = {k: sum(t.get(k, 0.0) for _, t in parts) for k in parts[0][1]}  # CPU seconds over workers
    tm = {"import": t_import, **tm, "total": time.perf_counter() - t_start}
    if a.out:
        json.dump(results, open(a.out, "w"))
    name = "reservoirpy" + ("_%dproc" % a.workers if a.workers > 1 else "") + ("_grams_once" if once else "")
    summarise(name, spec, results, tm)


if __name__ == "__main__":
    main()
