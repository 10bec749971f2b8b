#!/usr/bin/python3
"""A sweep's trials against an ESN written in plain numpy from the model format
(docs/model-format.md) and the run equations (rcnav/esn/run.h): for a few trials of a
`rcnav sweep` on a NARMA-10 task dataset, the numpy ESN rebuilt from each stored model
(`rcnav train` of the trial's reservoir, --out MODEL_DIR) must give the test NMSE that the sweep
reported for that trial to 1e-6 relative, one step ahead and in free run.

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
    print("numpy_reference: %s" % ("all agree" if not failed else "%d trials disagree" % failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
