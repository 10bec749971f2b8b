"""The fit + generate workload both sides of bench/python_peers.sh run (mg_fit_generate.py for
rcnav, rpy_fit_generate.py for ReservoirPy): its flags and defaults in one place, so the two
measure the same thing."""


def add_workload_args(ap):
    """Mackey-Glass, N = 500, spectral radius 1.1, leak 0.5, ridge 1e-6, 10,000 teacher-forced
    training steps (100 of warm-up), 1,000 generated."""
    ap.add_argument("--size", type=int, default=500)
    ap.add_argument("--sr", type=float, default=1.1)
    ap.add_argument("--lr", type=float, default=0.5)
    ap.add_argument("--ridge", type=float, default=1e-6)
    ap.add_argument("--train", type=int, default=10000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=100)
