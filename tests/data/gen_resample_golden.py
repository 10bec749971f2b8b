#!/usr/bin/python3
"""Golden data for tests/simulator/resample_test.cc, from an independent implementation.

scipy.signal.resample_poly(x, up, down) designs the same filter as Matlab's resample
(2*10*max(up, down) + 1 taps, windowed sinc with cut-off 1/max(up, down) of Nyquist, Kaiser
beta = 5, gain `up`), zero-pads both ends and centres output j on upsampled index down*j.

Run with /usr/bin/python3 (numpy + scipy from Debian):
    /usr/bin/python3 tests/simulator/gen_resample_golden.py
writes tests/simulator/data/resample_golden.npz with, for each case <name>:
    <name>_x  input  (T, C) float64
    <name>_y  output (ceil(T*p/q), C) float64, resample_poly along axis 0
    <name>_pq int64 [p, q]
plus firwin_q30 (scipy firwin(601, 1/30, window=('kaiser', 5))) and kaiser_21 (kaiser(21, 5)).
"""
import os

import numpy as np
import scipy
from scipy import signal

rng = np.random.default_rng(20081)
out = {}


def case(name, x, p, q):
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    y = signal.resample_poly(x, p, q, axis=0)  # padtype='constant' (zeros), window ('kaiser', 5)
    out[name + "_x"] = x
    out[name + "_y"] = np.ascontiguousarray(y)
    out[name + "_pq"] = np.array([p, q], dtype=np.int64)


noise = rng.standard_normal(3001)
case("q2", noise[:257], 1, 2)
case("q3", noise[:1000], 1, 3)
case("q30", noise[:2000], 1, 30)
case("q100", noise[:3001], 1, 100)
case("p3q2", noise[:301], 3, 2)
case("p2q3", noise[:301], 2, 3)
case("p6q4", noise[:120], 6, 4)  # not reduced: same as 3/2
case("short_q30", noise[:7], 1, 30)  # shorter than the 601-tap filter
case("short_q100", noise[:150], 1, 100)
case("single_q3", noise[:1], 1, 3)
case("const_q100", np.ones(1300), 1, 100)  # the notes' edge effect: 0.505, 1.088, 0.956, ...
t = np.arange(900)
case("multi_q30", np.stack([np.sin(t / 40.0), np.cos(t / 7.0), rng.uniform(size=900)], axis=1), 1, 30)

out["firwin_q30"] = signal.firwin(601, 1.0 / 30, window=("kaiser", 5.0))
out["kaiser_21"] = signal.windows.kaiser(21, 5.0)

path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "resample_golden.npz")
np.savez(path, **out)
print("wrote", path, "scipy", scipy.__version__, "numpy", np.__version__)
print("const_q100 first values:", out["const_q100_y"][:4, 0])
