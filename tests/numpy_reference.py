#!/usr/bin/python3
"""A sweep's trials against an ESN written in plain numpy from the model format
(docs/model-format.md) and the run equations (rcnav/esn/run.h):
1. for a few trials of a `rcnav sweep` on a NARMA-10 task dataset, the numpy ESN rebuilt from each
   stored model (`rcnav train` of the trial's reservoir, --out MODEL_DIR) must give the test NMSE
   that the sweep reported for that trial to 1e-6 relative, one step ahead and in free run;
2. on Mackey-Glass with λ chosen by 3-fold CV and two scores (one step, and a free run over a
   horizon), numpy also trains the readout itself from the model's reservoir weights: the fold
   runs from the zero state, their feature Grams, the ridge per λ and fold (bias unpenalised), the
   held-out NMSE, the refit; the chosen λ must be the sweep's and both scores agree to 1e-6.

    tests/numpy_reference.py path/to/rcnav
"""
import json, os, subprocess, sys, tempfile
import numpy as np

BIN = sys.argv[1] if len(sys.argv) > 1 else "build/server/rcnav"


def rcnav(*args, quiet=True):
    r = subprocess.run([BIN, *args] + (["--quiet"] if quiet else []), capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit("rcnav %s failed: %s" % (" ".join(args), r.stderr))
    return r.stdout


def load_model(d):
    m = json.load(open(os.path.join(d, "model.json")))
    L = lambda n: np.load(os.path.join(d, n + ".npy"))
    n = m["reservoir"]["size"]
    W = np.zeros((n, n))
    indptr, indices, data = L("w_res_indptr"), L("w_res_indices"), L("w_res_data")
    for i in range(n):  # CSR by hand: no scipy needed
        W[i, indices[indptr[i]:indptr[i + 1]]] = data[indptr[i]:indptr[i + 1]]
    return m, W, L("w_in"), L("w_fb"), L("bias"), L("w_out")


def numpy_nmse(model, u, y, begin, end, warmup, free):
    """x(t+1) = (1-a) x(t) + a tanh(W x + Win u(t) + Wfb y(t) + b); z(t) = [x(t+1); u(t); y(t); 1]
    (the readout's features); yhat(t+1) = Wout z(t); teacher-forced y(t+1) = y_d(t+1), free
    y(t+1) = yhat(t+1) after the warm-up. Scored: yhat(t+1) for t >= begin + warmup."""
    m, W, Win, Wfb, b, Wout = model
    a = m["reservoir"]["leak_rate"]
    f = m["readout"]["features"]
    x = np.zeros(W.shape[0])
    yt = y[begin].copy()
    pred, want = [], []
    for t in range(begin, end - 1):
        fb = Wfb @ yt if Wfb.shape[1] else 0.0  # (N, 0) without feedback
        x = (1 - a) * x + a * np.tanh(W @ x + Win @ u[t] + fb + b)
        z = np.concatenate([x if f["state"] else [], u[t] if f["input"] else [], yt if f["output"] else [],
                            [1.0] if f["bias"] else []])
        yhat = Wout @ z
        scored = t >= begin + warmup
        if scored:
            pred.append(yhat)
            want.append(y[t + 1])
        yt = yhat if (free and scored) else y[t + 1].copy()
    pred, want = np.array(pred), np.array(want)
    mse = ((pred - want) ** 2).mean(axis=0)
    return float((mse / want.var(axis=0)).mean())


def features(model, x, u, yt):
    f = model[0]["readout"]["features"]
    return np.concatenate([x if f["state"] else [], u if f["input"] else [], yt if f["output"] else [],
                           [1.0] if f["bias"] else []])


def numpy_cv_readout(model, u, y, T, folds, washout, lambdas):
    """rcnav's fold-Gram CV (rcnav/esn/cv.h) in numpy: fold f is the teacher-forced run over the
    steps [(T-1) f / k, (T-1) (f+1) / k) from the zero state, its first `washout` steps unused; λ
    minimises the mean over folds of the held-out NMSE of the ridge fitted on the other folds."""
    m, W, Win, Wfb, b, _ = model
    a = m["reservoir"]["leak_rate"]
    Z, Y = [], []
    for f in range(folds):
        t0, t1 = (T - 1) * f // folds, (T - 1) * (f + 1) // folds
        x = np.zeros(W.shape[0])
        zs, ys = [], []
        for t in range(t0, t1):
            fb = Wfb @ y[t] if Wfb.shape[1] else 0.0
            x = (1 - a) * x + a * np.tanh(W @ x + Win @ u[t] + fb + b)
            if t >= t0 + washout:
                zs.append(features(model, x, u[t], y[t]))
                ys.append(y[t + 1])
        Z.append(np.array(zs))
        Y.append(np.array(ys))
    F = Z[0].shape[1]
    D = np.eye(F)
    if m["readout"]["features"]["bias"]:
        D[-1, -1] = 0.0  # the bias column is not penalised
    G = [z.T @ z for z in Z]
    R = [z.T @ yy for z, yy in zip(Z, Y)]
    scores = []
    for lam in lambdas:
        e = []
        for f in range(folds):
            Gt = sum(G[g] for g in range(folds) if g != f)
            Rt = sum(R[g] for g in range(folds) if g != f)
            w = np.linalg.solve(Gt + lam * D, Rt)
            e.append((((Z[f] @ w - Y[f]) ** 2).mean(axis=0) / Y[f].var(axis=0)).mean())
        scores.append(np.mean(e))
    best = int(np.argmin(scores))
    w = np.linalg.solve(sum(G) + lambdas[best] * D, sum(R))
    return lambdas[best], w.T


def cv_part(work, d, failed):
    ds = rcnav("dataset", "task", "mackey_glass", "--length", "1700", "--seed", "3", "--data-dir", d, quiet=False).split()[0]
    table = np.load(os.path.join(d, "datasets", ds + ".npz"))
    cols = json.loads(bytes(table["meta"]))["columns"]
    y = table["values"][:, [cols.index("x")]]
    u = np.zeros((y.shape[0], 0))
    lambdas = list(np.logspace(-6, -1, 8))  # from 1e-6: at 1e-9 the Gram systems are too ill-conditioned for two solvers to agree to 1e-6
    base = {"size": 40, "seed": 7, "feedback": True}
    readout = {"cv": {"lambdas": lambdas, "folds": 3}}
    spec = {"kind": "sweep", "dataset": ds, "inputs": [], "outputs": ["x"], "reservoir": base, "washout": 50,
            "end": 1200, "test_end": 1700, "readout": readout, "scores": ["free_run_nmse", "one_step_nmse"],
            "horizon": 150, "warmup": 50, "grid": {"spectral_radius": [0.8, 1.1], "leak_rate": [0.4, 1.0]}, "seeds": 1}
    cfg = os.path.join(work, "sweep_cv.json")
    json.dump(spec, open(cfg, "w"))
    out = os.path.join(work, "sweep_cv_result.json")
    rcnav("sweep", cfg, "--data-dir", d, "--out", out)
    for e in json.load(open(out))["leaderboard"]:
        res = dict(base, **e["params"])
        mdir = os.path.join(work, "model_cv_%d" % e["point"])
        rcnav("train", ds, "--data-dir", d, "--no-inputs", "--outputs", "x", "--reservoir", json.dumps(res),
              "--washout", "50", "--end", "1200", "--readout", json.dumps({"cv": None}), "--out", mdir)
        m = load_model(mdir)  # the reservoir's weights; numpy fits the readout itself
        lam, w_out = numpy_cv_readout(m, u, y, 1200, 3, 50, lambdas)
        model = m[:5] + (w_out,)
        mine = {"one_step_nmse": numpy_nmse(model, u, y, 1200, 1700, 50, False),
                "free_run_nmse": numpy_nmse(model, u, y, 1200, 1200 + 50 + 150 + 1, 50, True)}
        ok_lam = lam == e["lambda_per_seed"][0]
        failed += not ok_lam
        print("numpy_reference: cv λ %s: numpy %.3g, rcnav sweep %.3g %s"
              % (json.dumps(e["params"]), lam, e["lambda_per_seed"][0], "ok" if ok_lam else "FAIL"))
        for score, v in mine.items():
            theirs = e["metrics"][score]["per_seed"][0]
            rel = abs(v - theirs) / abs(theirs)
            ok = rel < 1e-6
            failed += not ok
            print("numpy_reference: cv %-14s %s: numpy %.10g, rcnav sweep %.10g (rel. diff %.1e) %s"
                  % (score, json.dumps(e["params"]), v, theirs, rel, "ok" if ok else "FAIL"))
    return failed


def main():
    work = tempfile.mkdtemp(prefix="rcnav-numpy-")
    d = os.path.join(work, "data")
    ds = rcnav("dataset", "task", "narma", "--length", "1600", "--seed", "4", "--data-dir", d, quiet=False).split()[0]
    table = np.load(os.path.join(d, "datasets", ds + ".npz"))
    cols = json.loads(bytes(table["meta"]))["columns"]
    v = table["values"]
    u, y = v[:, [cols.index("u")]], v[:, [cols.index("y")]]
    failed = 0
    for mode, feedback in (("teacher_forced", False), ("free", True)):
        base = {"size": 30, "seed": 5, "feedback": feedback}
        spec = {"kind": "sweep", "dataset": ds, "reservoir": base, "washout": 50, "end": 1200, "test_end": 1600,
                "readout": {"cv": None, "ridge": {"lambda": 1e-6}}, "mode": mode, "warmup": 50,
                "grid": {"spectral_radius": [0.5, 0.95], "leak_rate": [0.6, 1.0]}, "seeds": 1}
        cfg = os.path.join(work, "sweep_%s.json" % mode)
        json.dump(spec, open(cfg, "w"))
        out = os.path.join(work, "sweep_%s_result.json" % mode)
        rcnav("sweep", cfg, "--data-dir", d, "--out", out)
        board = json.load(open(out))["leaderboard"]
        for e in board:
            res = dict(base, **e["params"])
            mdir = os.path.join(work, "model_%s_%d" % (mode, e["point"]))
            rcnav("train", ds, "--data-dir", d, "--reservoir", json.dumps(res), "--washout", "50", "--end", "1200",
                  "--readout", json.dumps({"cv": None, "ridge": {"lambda": 1e-6}}), "--out", mdir)
            mine = numpy_nmse(load_model(mdir), u, y, 1200, 1600, 50, mode == "free")
            theirs = e["nmse_per_seed"][0]
            rel = abs(mine - theirs) / abs(theirs)
            ok = rel < 1e-6
            failed += not ok
            print("numpy_reference: %-14s %s: numpy %.10g, rcnav sweep %.10g (rel. diff %.1e) %s"
                  % (mode, json.dumps(e["params"]), mine, theirs, rel, "ok" if ok else "FAIL"))
    failed = cv_part(work, d, failed)
    print("numpy_reference: %s" % ("all agree" if not failed else "%d trials disagree" % failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
