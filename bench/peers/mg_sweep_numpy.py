#!/usr/bin/python3
"""The reference sweep (bench/peers_sweep.sh) as a careful numpy/scipy user writes it: rcnav's
ESN equations and weight laws, every trial built, trained (λ by 3-fold CV) and scored here.

    /usr/bin/python3 bench/peers/mg_sweep_numpy.py SPEC.json [--workers W] [--out TRIALS.json]

Per trial (N = spec size, one output y = x(t) fed back, no inputs):
  W     scipy.sparse CSR, every row round(connectivity N) non-zeros in distinct uniform columns,
        values U(-1, 1) (rcnav's law), scaled to the spectral radius from scipy's ARPACK
        (eigs, k = 1, largest magnitude); Wfb ternary: -s, +s with probability p each, else 0;
        no bias. The weights come from numpy's default_rng(seed): the same seed gives the same
        unscaled W at every point, as in rcnav (the numbers themselves differ from rcnav's).
  state x(t+1) = (1 - a) x(t) + a tanh(W x(t) + Wfb y(t)), x = 0 at the start of every run.
  runs  the 3 training fold segments and the test rows' teacher-forced run are independent
        runs of the same W, advanced side by side as the columns of one (N, 4) block (one
        sparse-times-dense product per step); Wfb y(t) is precomputed for every step.
  ridge features z = [x(t+1); 1], target y(t+1); Gram and cross terms per fold once; for each
        fold and λ a Cholesky solve of (G_train + λ D) w = r (D: the bias unpenalised), the 8
        candidates of a fold scored at once by one-step NMSE on its held-out rows; λ minimises
        the mean over folds; refit on the 3 folds' Gram sum.
  test  one-step NMSE over the test steps after the warm-up (the teacher-forced column), then a
        free run from the warm-up's state (the first step fed the true y, then its own outputs),
        NMSE over `horizon` steps.
Prints its timings (build, states, readout, test) and the summary (mg_sweep_common.summarise).
"""
import argparse, json, os, sys, time

t_start = time.perf_counter()
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from mg_sweep_common import load_spec, nmse, segments, summarise, trials

t_import = time.perf_counter() - t_start


def build(spec, pt, seed):
    n = spec["size"]
    m = max(1, int(round(spec["connectivity"] * n)))
    rng = np.random.default_rng(seed)
    cols = np.sort(np.argsort(rng.random((n, n)), axis=1)[:, :m], axis=1)
    vals = rng.uniform(-1.0, 1.0, (n, m))
    W = sp.csr_matrix((vals.ravel(), cols.ravel(), np.arange(0, n * m + 1, m)), shape=(n, n))
    rho = abs(spla.eigs(W, k=1, which="LM", return_eigenvectors=False)[0])
    W = (W * (pt["spectral_radius"] / rho)).tocsr()
    s, p = pt["feedback_weights.scale"], spec["p_feedback"]
    u = rng.random(n)
    wfb = np.where(u < p, -s, np.where(u < 2 * p, s, 0.0))
    return W, wfb


def run_block(W, wfb, a, U):
    """States of independent teacher-forced runs side by side: U (L, runs) holds y(t) of each run
    (zero-padded), returns X (L, N, runs), X[i] = x(i + 1)."""
    L, R = U.shape
    pre = wfb[None, :, None] * U[:, None, :]  # Wfb y(t) of every step and run
    X = np.empty((L, W.shape[0], R))
    x = np.zeros((W.shape[0], R))
    for i in range(L):
        if a == 1.0:
            x = np.tanh(W @ x + pre[i])
        else:
            x = (1.0 - a) * x + a * np.tanh(W @ x + pre[i])
        X[i] = x
    return X


def cho_solve(G, r, lam, bias):
    A = G + lam * np.diag(bias)
    return sla.cho_solve(sla.cho_factor(A, lower=True, check_finite=False), r, check_finite=False)


def trial(spec, y, pt, seed, tm):
    a, wash, warm, hor = pt["leak_rate"], spec["washout"], spec["warmup"], spec["horizon"]
    tb, te = spec["test_begin"], spec["test_end"]
    t0 = time.perf_counter()
    W, wfb = build(spec, pt, seed)
    t1 = time.perf_counter()
    segs = segments(spec)
    test_steps = te - tb - 1
    L = max(max(e - b for b, e in segs), test_steps)
    U = np.zeros((L, len(segs) + 1))
    for f, (b, e) in enumerate(segs):
        U[: e - b, f] = y[b:e]
    U[:test_steps, -1] = y[tb : tb + test_steps]
    X = run_block(W, wfb, a, U)
    t2 = time.perf_counter()
    n = W.shape[0]
    D = np.ones(n + 1)
    D[-1] = 0.0  # the bias column is not penalised
    F, Y, G, R = [], [], [], []
    for f, (b, e) in enumerate(segs):
        Ff = np.hstack([X[wash : e - b, :, f], np.ones((e - b - wash, 1))])
        Yf = y[b + wash + 1 : e + 1]
        F.append(Ff)
        Y.append(Yf)
        G.append(Ff.T @ Ff)
        R.append(Ff.T @ Yf)
    lams = spec["lambdas"]
    score = np.zeros(len(lams))
    for k in range(len(segs)):
        Gt = sum(G[j] for j in range(len(segs)) if j != k)
        Rt = sum(R[j] for j in range(len(segs)) if j != k)
        Wk = np.stack([cho_solve(Gt, Rt, lam, D) for lam in lams], axis=1)  # (N + 1, λ count)
        P = F[k] @ Wk
        e2 = np.mean((P - Y[k][:, None]) ** 2, axis=0) / np.var(Y[k])
        score += np.where(np.isfinite(e2), e2, np.inf)
    best = int(np.argmin(score))  # first of the smallest mean over folds
    w = cho_solve(sum(G), sum(R), lams[best], D)
    t3 = time.perf_counter()
    Xt = X[:test_steps, :, -1]
    one = nmse(Xt[warm:] @ w[:n] + w[n], y[tb + warm + 1 : tb + test_steps + 1])
    x, yfb = Xt[warm - 1].copy(), y[tb + warm]
    out = np.empty(hor)
    wx, wb = w[:n], w[n]
    for h in range(hor):
        if a == 1.0:
            x = np.tanh(W @ x + wfb * yfb)
        else:
            x = (1.0 - a) * x + a * np.tanh(W @ x + wfb * yfb)
        yfb = x @ wx + wb
        out[h] = yfb
    free = nmse(out, y[tb + warm + 1 : tb + warm + 1 + hor])
    t4 = time.perf_counter()
    for k, d in (("build", t1 - t0), ("states", t2 - t1), ("readout", t3 - t2), ("test", t4 - t3)):
        tm[k] = tm.get(k, 0.0) + d
    return {"lambda": lams[best], "one_step_nmse": one, "free_run_nmse": free}


def chunk(spec_path, items):
    spec, y = load_spec(spec_path)
    tm, out = {}, []
    for p, pt, seed in items:
        out.append(dict(point=p, params=pt, seed=seed, **trial(spec, y, pt, seed, tm)))
    return out, tm


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spec")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out")
    a = ap.parse_args()
    t0 = time.perf_counter()
    spec, _ = load_spec(a.spec)
    items = trials(spec)
    if spec["warmup"] < 1 or spec["warmup"] + spec["horizon"] > spec["test_end"] - spec["test_begin"] - 1:
        raise SystemExit("mg_sweep_numpy: need 1 <= warmup and warmup + horizon <= test steps")
    if a.workers == 1:
        results, tm = chunk(a.spec, items)
    else:
        from joblib import Parallel, delayed
        parts = Parallel(n_jobs=a.workers, backend="loky")(
            delayed(chunk)(a.spec, items[i :: a.workers]) for i in range(a.workers))
        results = sorted((r for part, _ in parts for r in part), key=lambda r: (r["point"], r["seed"]))
        tm = {k: sum(t.get(k, 0.0) for _, t in parts) for k in parts[0][1]}  # CPU seconds over workers
    tm = {"import": t_import, **tm, "total": time.perf_counter() - t_start}
    if a.out:
        json.dump(results, open(a.out, "w"))
    summarise("numpy" if a.workers == 1 else "numpy_%dproc" % a.workers, spec, results, tm)


if __name__ == "__main__":
    main()
