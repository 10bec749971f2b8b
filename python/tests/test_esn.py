"""rcnav.ESN, rcnav.sweep and rcnav.datasets against an ESN written in plain numpy.

The reference reads the reservoir's weights from the model directory ESN.save writes (the
server's model format), fits its own ridge readout (bias unpenalised) and runs the equations of
the documented alignment: x(t) = (1-a) x(t-1) + a tanh(W x(t-1) + Win X[t] + Wfb y(t-1) + b),
z(t) = [x(t); X[t]; y(t-1); 1] (the readout's features), prediction of Y[t] = Wout z(t), with
y(t-1) = Y[t-1] (teacher forcing, 0 before the first row) or the previous prediction (free run).
"""
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from _engine import engine

rcnav = engine()


# the model-format reader of tests/numpy_reference.py (the repository's numpy reference)
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from numpy_reference import load_model  # noqa: E402


def load_weights(d):
    return load_model(d)[:5]


class NumpyESN:
    def __init__(self, d):
        self.m, self.W, self.Win, self.Wfb, self.b = load_weights(d)
        self.a = self.m["reservoir"]["leak_rate"]
        self.f = self.m["readout"]["features"]

    def z(self, x, u, yp):
        f = self.f
        return np.concatenate([x if f["state"] else [], u if f["input"] else [], yp if f["output"] else [],
                               [1.0] if f["bias"] else []])

    def states(self, X, Y, x=None, yp=None, wout=None, free_from=None):
        """Features per step (teacher forcing; with wout and free_from: free from that step on)."""
        T = Y.shape[0] if Y is not None else X.shape[0]
        O = self.Wfb.shape[1] if self.Wfb.shape[1] else (Y.shape[1] if Y is not None else wout.shape[0])
        x = np.zeros(self.W.shape[0]) if x is None else x.copy()
        yp = np.zeros(O) if yp is None else yp.copy()
        Z, P = [], []
        for t in range(T):
            u = X[t] if X is not None else np.zeros(0)
            fb = self.Wfb @ yp if self.Wfb.shape[1] else 0.0
            x = (1 - self.a) * x + self.a * np.tanh(self.W @ x + self.Win @ u + fb + self.b)
            z = self.z(x, u, yp)
            Z.append(z)
            if wout is not None:
                P.append(wout @ z)
            free = free_from is not None and t >= free_from
            yp = P[-1] if free else Y[t]
        return np.array(Z), (np.array(P) if P else None), x

    def fit(self, Xs, Ys, warmup, lam):
        G = R = 0
        for X, Y in zip(Xs, Ys):
            Z, _, _ = self.states(X, Y)
            G = G + Z[warmup:].T @ Z[warmup:]
            R = R + Z[warmup:].T @ Y[warmup:]
        D = np.eye(G.shape[0])
        if self.f["bias"]:
            D[-1, -1] = 0.0
        return np.linalg.solve(G + lam * D, R).T


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def narma():
    d = rcnav.datasets.narma(order=10, length=2501, seed=4)  # X, Y: 2500 aligned rows
    return d.X, d.Y


def test_fit_run_and_generate_match_numpy(tmp_path, narma):
    X, Y = narma
    esn = rcnav.ESN(size=60, spectral_radius=0.9, leak_rate=0.7, feedback=True, seed=3, ridge=1e-4,
                    features={"output": True})
    esn.fit(X[:1500], Y[:1500], warmup=50)
    esn.save(tmp_path / "m")
    ref = NumpyESN(str(tmp_path / "m"))
    w = ref.fit([X[:1500]], [Y[:1500]], 50, 1e-4)
    assert rel(esn.w_out, w) < 1e-8
    # teacher-forced and free predictions on new rows, from the zero state
    mine_tf = esn.run(X[1500:2000], Y[1500:2000], reset=True)
    _, ref_tf, _ = ref.states(X[1500:2000], Y[1500:2000], wout=esn.w_out)
    assert mine_tf.shape == (500, 1)
    assert rel(mine_tf, ref_tf) < 1e-9
    mine_free = esn.run(X[1500:2000], reset=True)
    _, ref_free, _ = ref.states(X[1500:2000], Y[1500:2000], wout=esn.w_out, free_from=0)
    assert rel(mine_free, ref_free) < 1e-6
    # the control: the same free run fed the teacher's outputs instead differs (feedback matters)
    assert rel(mine_free, ref_tf) > 1e-3
    # a generation after a warm-up continues the warm-up's state
    gen = esn.generate(200, warmup=Y[2000:2100], warmup_inputs=X[2000:2100], inputs=X[2100:2300], reset=True)
    _, ref_gen, _ = ref.states(X[2000:2300], Y[2000:2300], wout=esn.w_out, free_from=100)
    assert rel(gen, ref_gen[100:]) < 1e-6


def test_a_generator_dreams_mackey_glass_like_numpy(tmp_path):
    y = rcnav.datasets.mackey_glass(length=2600, seed=2).columns["x"]
    esn = rcnav.ESN(size=100, spectral_radius=1.1, leak_rate=0.5, feedback=True, seed=5, ridge=1e-6)
    esn.fit(None, y[:2000], warmup=100)
    after_fit = esn.state
    dream = esn.generate(300)  # continues the end of the training rows
    esn.save(tmp_path / "g")
    ref = NumpyESN(str(tmp_path / "g"))
    _, _, x_end = ref.states(None, y[:2000].reshape(-1, 1))
    assert rel(after_fit, x_end) < 1e-9
    _, ref_dream, _ = ref.states(None, y[1999:2300].reshape(-1, 1), x=x_end, yp=y[1999:2000],
                                 wout=esn.w_out, free_from=0)
    assert rel(dream, ref_dream[:300]) < 1e-6
    nmse = np.mean((dream[:, 0] - y[2000:2300]) ** 2) / np.var(y[2000:2300])
    assert nmse < 0.5  # it generates the series, not noise


def test_cv_and_batches_of_sequences(narma):
    X, Y = narma
    esn = rcnav.ESN(size=40, seed=2, cv={"lambdas": [1e-8, 1e-4, 1e-1], "folds": 3})
    seqs_x, seqs_y = [X[:600], X[600:1300], X[1300:2000]], [Y[:600], Y[600:1300], Y[1300:2000]]
    esn.fit(seqs_x, seqs_y, warmup=30)
    assert esn.info["cross_validated"]
    assert esn.info["lambda"] in (1e-8, 1e-4, 1e-1)
    assert len(esn.info["cv_nmse"]) == 3
    outs = esn.run([X[2000:2200], X[2200:2500]], [Y[2000:2200], Y[2200:2500]])
    assert [o.shape for o in outs] == [(200, 1), (300, 1)]
    one = esn.run(X[2200:2500], Y[2200:2500], reset=True)
    np.testing.assert_array_equal(outs[1], one)  # each sequence of a batch from the zero state


def test_save_load_round_trip_and_thread_independence(tmp_path, narma):
    X, Y = narma
    a = rcnav.ESN(size=50, seed=9, ridge=1e-5, threads=1).fit(X[:1000], Y[:1000], warmup=20)
    b = rcnav.ESN(size=50, seed=9, ridge=1e-5, threads=2).fit(X[:1000], Y[:1000], warmup=20)
    np.testing.assert_array_equal(a.w_out, b.w_out)
    a.save(tmp_path / "m")
    c = rcnav.load(tmp_path / "m")
    np.testing.assert_array_equal(c.w_out, a.w_out)
    np.testing.assert_array_equal(c.state, a.state)
    np.testing.assert_array_equal(c.run(X[1000:1100], Y[1000:1100]), a.run(X[1000:1100], Y[1000:1100]))
    assert c.params == a.params


def test_errors_name_the_field(narma):
    X, Y = narma
    with pytest.raises(rcnav.ConfigError) as e:
        rcnav.ESN(size=0)
    assert e.value.field == "reservoir.size" and isinstance(e.value, ValueError)
    with pytest.raises(rcnav.ConfigError) as e:
        rcnav.ESN(spectral_radius=0.9, leak_rate=1.5)
    assert e.value.field == "reservoir.leak_rate"
    with pytest.raises(rcnav.ConfigError) as e:
        rcnav.ESN(colour=3)
    assert "colour" in e.value.field
    esn = rcnav.ESN(size=20)
    with pytest.raises(rcnav.ConfigError) as e:
        esn.run(X[:10], Y[:10])
    assert e.value.code == "unprocessable"
    with pytest.raises(rcnav.ConfigError) as e:
        esn.fit(X[:100], Y[:90])
    assert e.value.field == "X"
    esn.fit(X[:300], Y[:300], warmup=10)
    with pytest.raises(rcnav.ConfigError) as e:
        esn.run(np.zeros((10, 3)), Y[:10])
    assert e.value.field == "X"
    with pytest.raises(rcnav.ConfigError):
        esn.fit(X[:100], Y[:100], warmup=200)


def test_sweep_trials_are_fits_of_their_point_and_the_board_is_sorted(narma):
    X, Y = narma
    seen = []
    board = rcnav.sweep({"spectral_radius": [0.5, 0.95], "leak_rate": [0.5, 1.0]}, (X[:2000], Y[:2000]),
                        metrics=["one_step_nmse"], seeds=2, reservoir={"size": 40, "seed": 3},
                        readout={"cv": None, "ridge": {"lambda": 1e-5}}, warmup=50, test_warmup=50, train=1500,
                        progress=lambda stage, f: seen.append(f))
    assert len(board) == 4 and board.parameters == ["leak_rate", "spectral_radius"]
    means = board.array["one_step_nmse_mean"]
    assert np.all(np.diff(means) >= 0)
    assert seen and seen == sorted(seen)
    # a trial by hand: fit the point's ESN on the training rows, run the test rows from zero
    row = board.array[1]
    for s in range(2):
        esn = rcnav.ESN(size=40, seed=3 + s, spectral_radius=row["spectral_radius"], leak_rate=row["leak_rate"], ridge=1e-5)
        esn.fit(X[:1500], Y[:1500], warmup=50)
        p = esn.run(X[1500:2000], Y[1500:2000], reset=True)[50:]
        want = Y[1550:2000]
        nmse = float(np.mean((p - want) ** 2) / np.var(want))
        assert abs(nmse - board.result["leaderboard"][1]["metrics"]["one_step_nmse"]["per_seed"][s]) <= 1e-12 * nmse
    best = board.best["model"]
    assert isinstance(best, rcnav.ESN) and best.fitted
    assert board.best["params"] == {k: board.array[0][k].item() for k in board.parameters}


def test_datasets_are_the_services_task_datasets():
    d = rcnav.datasets.memory_capacity(max_delay=5, length=300, seed=2)
    assert d.inputs == ["u"] and d.outputs == [f"y_{k}" for k in range(1, 6)]
    u = d.columns["u"]
    # y_k(t+1) = u(t-k): the task's own definition, checked on the columns
    for k in range(1, 6):
        np.testing.assert_array_equal(d.columns[f"y_{k}"][k + 1:], u[:-k - 1])
    assert rcnav.datasets.mackey_glass(length=50, seed=1).rows == 50
    with pytest.raises(rcnav.ConfigError) as e:
        rcnav.datasets.task("mackey_glass", length=10, colour=1)
    assert e.value.field == "colour"


def test_a_sweep_on_a_task_dataset_is_the_services_sweep(tmp_path):
    """rcnav.sweep on a Dataset gives the leaderboard `rcnav sweep` gives on the same task dataset."""
    import subprocess
    binary = os.environ.get("RCNAV_BIN", "")
    if not binary or not os.path.exists(binary):
        pytest.skip("RCNAV_BIN (the rcnav program) is not given")
    data = str(tmp_path / "data")
    ds = subprocess.run([binary, "dataset", "task", "mackey_glass", "--length", "1500", "--seed", "3", "--data-dir", data],
                        check=True, capture_output=True, text=True).stdout.split()[0]
    space = {"spectral_radius": [0.8, 1.1], "leak_rate": [0.5, 1.0]}
    req = {"kind": "sweep", "dataset": ds, "inputs": [], "outputs": ["x"], "reservoir": {"size": 40, "seed": 2, "feedback": True},
           "washout": 50, "end": 1200, "readout": {"cv": None, "ridge": {"lambda": 1e-6}}, "grid": space, "seeds": 2,
           "scores": ["free_run_nmse", "one_step_nmse"], "horizon": 100, "warmup": 50}
    (tmp_path / "sweep.json").write_text(json.dumps(req))
    subprocess.run([binary, "sweep", str(tmp_path / "sweep.json"), "--data-dir", data, "--quiet", "--out", str(tmp_path / "r.json")],
                   check=True, capture_output=True)
    theirs = json.loads((tmp_path / "r.json").read_text())["leaderboard"]
    mine = rcnav.sweep(space, rcnav.datasets.mackey_glass(length=1500, seed=3), inputs=[], outputs=["x"],
                       metrics=["free_run_nmse", "one_step_nmse"], horizon=100, seeds=2,
                       reservoir={"size": 40, "seed": 2, "feedback": True}, readout={"cv": None, "ridge": {"lambda": 1e-6}},
                       warmup=50, test_warmup=50, train=1200).result["leaderboard"]
    strip = lambda b: [{k: v for k, v in e.items() if k != "cost"} for e in b]
    assert strip(mine) == strip(theirs)


def test_mistakes_a_new_user_makes_get_clear_errors_and_never_wrong_numbers(narma):
    X, Y = narma
    y = rcnav.datasets.mackey_glass(length=1200, seed=1).columns["x"]
    g = rcnav.ESN(size=50, feedback=True, ridge=1e-6, threads=1).fit(None, y[:800], warmup=50)
    for bad in (-1, 0, 2**31, 10**12, 1.5):
        with pytest.raises(rcnav.ConfigError) as e:
            g.generate(bad)
        assert e.value.args[0].startswith("n_steps"), e.value
    # NaN in the data: refused naming the row, the state untouched
    s0 = g.state
    with pytest.raises(rcnav.ConfigError) as e:
        g.run(None, np.array([0.5, np.nan, 0.5]))
    assert e.value.field == "Y[1]"
    np.testing.assert_array_equal(g.state, s0)
    with pytest.raises(rcnav.ConfigError):
        g.state = np.full(50, np.nan)
    # a snapshot of a model with feedback is its state and the output it feeds back next
    snap = (g.state, g.last_output)
    d1 = g.generate(100)
    g.run(None, y[800:900])
    g.set_state(*snap)
    np.testing.assert_array_equal(g.generate(100), d1)
    # a fit's ridge= is for that fit only; ridge and cv together are refused
    e = rcnav.ESN(size=30, ridge=1e-6, threads=1)
    assert e.fit(X[:500], Y[:500], ridge=1e-3).info["lambda"] == 1e-3
    assert e.fit(X[:500], Y[:500]).info["lambda"] == 1e-6
    with pytest.raises(rcnav.ConfigError):
        e.fit(X[:500], Y[:500], ridge=1e-4, cv={"lambdas": [1e-4, 1e-2]})
    with pytest.raises(rcnav.ConfigError) as err:
        e.fit(X[:500], Y[:500], warmup=None)
    assert err.value.args[0].startswith("warmup")
    # a model with inputs generates one step per input row
    f = rcnav.ESN(size=30, feedback=True, ridge=1e-6).fit(X[:500], Y[:500], warmup=20)
    with pytest.raises(rcnav.ConfigError) as err:
        f.generate(100, inputs=X[500:550])
    assert err.value.args[0].startswith("inputs")
    # nothing to learn from: no inputs and no feedback
    with pytest.raises(rcnav.ConfigError) as err:
        rcnav.ESN(size=20).fit(None, y[:300])
    assert err.value.code == "unprocessable"
    # the caller's dicts are not changed; numpy scalars are numbers; NaN is named
    d = {"scale": 0.3}
    assert rcnav.ESN(input=d, input_scale=0.5).params["input"]["scale"] == 0.5 and d == {"scale": 0.3}
    assert rcnav.ESN(size=np.int64(40), spectral_radius=np.float32(0.5)).params["size"] == 40
    with pytest.raises(rcnav.ConfigError) as err:
        rcnav.ESN(spectral_radius=float("nan"))
    assert "spectral_radius" in err.value.args[0]
    # files: OSError naming the path
    with pytest.raises(OSError) as err:
        rcnav.load("/nonexistent/model")
    assert "/nonexistent/model" in str(err.value)


def test_a_sweep_ranks_a_diverging_point_last_and_takes_numpy_values(narma):
    X, Y = narma
    board = rcnav.sweep({"activation": ["tanh", "identity"], "spectral_radius": np.array([0.9, 3.0])}, (X[:1500], Y[:1500]),
                        metrics="one_step_nmse", seeds=1, reservoir={"size": 30}, readout={"cv": None, "ridge": {"lambda": 1e-6}},
                        warmup=50, test_warmup=50, train=1000)
    last = board.array[-1]
    assert last["activation"] == "identity" and last["spectral_radius"] == 3.0
    assert np.isnan(last["one_step_nmse_mean"])
    assert np.all(np.isfinite(board.array["one_step_nmse_mean"][:-1]))
    assert "failures" in board.result["leaderboard"][-1]


def test_float32_arrays_are_read_in_place_and_match_float64_of_the_same_values(tmp_path, narma):
    """float32 and float64 C-contiguous arrays reach the engine without a copy (no Python-side
    allocation of their size, no conversion in the bindings); float32 data give the numbers of the
    same values in float64 (the engine widens each value), the numpy reference included."""
    import tracemalloc

    X, Y = narma
    X32, Y32 = X[:2000].astype(np.float32), Y[:2000].astype(np.float32)
    X64, Y64 = X32.astype(np.float64), Y32.astype(np.float64)  # the same values
    kw = dict(size=60, spectral_radius=0.9, leak_rate=0.7, feedback=True, seed=3, ridge=1e-4)
    big = np.tile(X32, (50, 1)), np.tile(Y32, (50, 1))  # 100,000 rows: 1.2 MB of float32
    before = rcnav._rcnav.converted_bytes()
    tracemalloc.start()
    rcnav.ESN(**kw).fit(*big, warmup=50)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < big[0].nbytes / 4, peak  # numpy allocations are traced: no copy of X or Y
    a = rcnav.ESN(**kw).fit(X32[:1500], Y32[:1500], warmup=50)
    p32 = a.run(X32[1500:], Y32[1500:], reset=True)
    f32 = a.run(X32[1500:], reset=True)
    assert rcnav._rcnav.converted_bytes() == before  # nothing converted in the bindings either
    assert p32.dtype == np.float32 and f32.dtype == np.float32
    b = rcnav.ESN(**kw).fit(X64[:1500], Y64[:1500], warmup=50)
    assert np.array_equal(a.w_out, b.w_out)
    p64 = b.run(X64[1500:], Y64[1500:], reset=True)
    assert p64.dtype == np.float64
    assert np.array_equal(p32, p64.astype(np.float32))
    assert np.array_equal(f32, b.run(X64[1500:], reset=True).astype(np.float32))
    assert b.run(X64[1500:], Y64[1500:], reset=True, dtype=np.float32).dtype == np.float32
    # against the numpy reference on the float64 values
    b.save(tmp_path / "m")
    ref = NumpyESN(str(tmp_path / "m"))
    assert rel(a.w_out, ref.fit([X64[:1500]], [Y64[:1500]], 50, 1e-4)) < 1e-8
    _, ref_tf, _ = ref.states(X64[1500:], Y64[1500:], wout=a.w_out)
    assert rel(p32.astype(np.float64), ref_tf) < 1e-6  # float32 rounding of the outputs
    # the control: a Fortran-ordered (or float16) array is converted, once, on the Python side
    assert rcnav.ESN(**kw).fit(np.asfortranarray(X64[:200]), Y64[:200].astype(np.float16)).fitted
    with pytest.raises(rcnav.ConfigError, match="dtype"):
        a.run(X32, dtype=np.int32)
    g = a.generate(20, inputs=X32[:20])
    assert g.dtype == np.float32 and np.array_equal(g, a.generate(20, inputs=X64[:20], dtype="float32") * 0 + g)


def test_an_esn_pickles_fitted_or_not(narma):
    import copy
    import pickle

    X, Y = narma
    esn = rcnav.ESN(size=50, leak_rate=0.6, feedback=True, seed=9, ridge=1e-5).fit(X[:1000], Y[:1000], warmup=20)
    esn.run(X[1000:1100], Y[1000:1100])  # a state that is not the fit's
    twin = pickle.loads(pickle.dumps(esn))
    assert twin.fitted and np.array_equal(twin.w_out, esn.w_out)
    assert np.array_equal(twin.state, esn.state) and np.array_equal(twin.last_output, esn.last_output)
    assert np.array_equal(twin.generate(100, inputs=X[1100:1200]), esn.generate(100, inputs=X[1100:1200]))
    assert twin.params == esn.params and twin.info == esn.info
    assert np.array_equal(copy.deepcopy(esn).w_out, esn.w_out)
    blank = pickle.loads(pickle.dumps(rcnav.ESN(size=77, leak_rate=0.3, cv={"lambdas": [1e-6, 1e-3]})))
    assert not blank.fitted and blank.params["size"] == 77 and blank.params["leak_rate"] == 0.3
    assert blank.readout["cv"]["lambdas"] == [1e-6, 1e-3]
    # the same fit as a new ESN with these parameters
    fresh = rcnav.ESN(size=77, leak_rate=0.3, cv={"lambdas": [1e-6, 1e-3]}).fit(X[:600], Y[:600])
    assert np.array_equal(blank.fit(X[:600], Y[:600]).w_out, fresh.w_out)
    # the readout options travel too: a float-precision, cross-validated model runs and refits the same
    f32 = rcnav.ESN(size=50, seed=4, precision="float", cv={"lambdas": [1e-5, 1e-2], "folds": 2}).fit(X[:800], Y[:800])
    twin = pickle.loads(pickle.dumps(f32))
    assert twin.readout == f32.readout and twin.readout["precision"] == "float"
    assert np.array_equal(twin.run(X[800:900], reset=True), f32.run(X[800:900], reset=True))
    assert np.array_equal(twin.fit(X[:700], Y[:700]).w_out, f32.fit(X[:700], Y[:700]).w_out)
    # the control: the model files alone (rcnav.load) run in double, not the same numbers
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        f32.save(os.path.join(d, "m"))
        loaded = rcnav.load(os.path.join(d, "m"))
    assert not np.array_equal(loaded.run(X[800:900], reset=True), f32.run(X[800:900], reset=True))


def test_sweep_errors_name_the_arguments_of_sweep(narma):
    X, Y = narma
    data = (X[:600], Y[:600])
    cases = [({"space": {"leak_rate": [2.0]}}, "space.leak_rate[0]"),
             ({"warmup": -1}, "warmup"), ({"test_warmup": 10**6}, "test_warmup"),
             ({"metrics": ["no_such_metric"]}, "metrics"), ({"reservoir": {"size": -3}}, "reservoir.size")]
    mg = rcnav.datasets.mackey_glass(length=500, seed=1)
    for train in (1.0, 0, 600):
        with pytest.raises(rcnav.ConfigError) as e:
            rcnav.sweep({"leak_rate": [0.5]}, mg, inputs=[], outputs=["x"], seeds=1, train=train)
        assert e.value.field == "train", str(e.value)
    for kw, field in cases:
        args = {"space": {"leak_rate": [0.5]}, "seeds": 1, **kw}
        with pytest.raises(rcnav.ConfigError) as e:
            rcnav.sweep(args.pop("space"), data, **args)
        assert e.value.field.startswith(field) and str(e.value).startswith(field), (kw, str(e.value))


def test_python_threads_may_call_the_engine_at_once(narma):
    """Fits and runs from several Python threads (different thread counts, so the engine's context
    would be remade under another call) give the numbers of the same calls made one after another."""
    import threading

    X, Y = narma

    def work(i):
        e = rcnav.ESN(size=60, seed=10 + i, feedback=True, ridge=1e-4, threads=1 + i % 2).fit(X[:1500], Y[:1500], warmup=20)
        return e.w_out, e.run(X[1500:1800], reset=True)

    serial = [work(i) for i in range(6)]
    got = [None] * 6
    errors = []

    def run(i):
        try:
            got[i] = work(i)
        except Exception as exc:  # reported below, not lost in the thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors and all(not t.is_alive() for t in threads)
    for (w0, p0), (w1, p1) in zip(serial, got):
        assert np.array_equal(w0, w1) and np.array_equal(p0, p1)
