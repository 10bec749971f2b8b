#!/usr/bin/env bash
# The E4 workload as whole processes, rcnav beside the peers a Python user would pick
# (ReservoirPy 0.4.2 and a plain numpy ESN from the peers folder), alternated round by round on
# the same machine (docs/PERFORMANCE.md, issue 13's targets):
#
#   bash bench/peers_e4.sh PEERS_DIR [ROUNDS] [WORKLOAD_BENCH]
#
# PEERS_DIR holds reservoirpy-0.4.2.tar.gz, joblib-1.5.3.tar.gz and drivers/ (see its README);
# nothing of it enters the project: the sources are unpacked into a temporary folder and run
# with Debian's /usr/bin/python3 (python3-numpy, python3-scipy, python3-dill, python3-tqdm).
# Each round runs, one after the other, as whole processes timed from outside:
#   rcnav      WORKLOAD_BENCH (default build/bench/workload_bench) --whole-only=on: 30 reservoirs
#              of N = 400 built (spectral radius included), trained on 2400 teacher-forced noisy
#              steps and run free for 1200 (E4 shape, float states, 2 threads)
#   rpy        ReservoirPy 0.4.2, the same 30 reservoirs one after the other (drivers' `seq --n 30`)
#   rpy_par    ReservoirPy in 2 processes (`par --n 30 --workers 2`)
#   numpy      the numpy ESN with a sparse W (`seq --n 30 --w sparse`)
# and prints the wall seconds of each, then the medians and the ratios to rcnav's median.
# The peers' readout reads [1, x, u] (418 features), rcnav's [x, u, y, 1] (421).
set -euo pipefail
PEERS="${1:?usage: bench/peers_e4.sh PEERS_DIR [ROUNDS] [WORKLOAD_BENCH]}"
ROUNDS="${2:-3}"
BENCH="${3:-build/bench/workload_bench}"
PY=/usr/bin/python3
[ -x "$BENCH" ] || { echo "peers_e4: no $BENCH (build first)" >&2; exit 2; }
for f in reservoirpy-0.4.2.tar.gz joblib-1.5.3.tar.gz drivers/rpy04_bench.py drivers/np_esn.py; do
  [ -e "$PEERS/$f" ] || { echo "peers_e4: $PEERS/$f missing" >&2; exit 2; }
done
HERE=$(cd "$(dirname "$0")" && pwd)
. "$HERE/peers_lib.sh"
peers_unpack

timed() { peers_timed "$1" "$TMP/$1.out" "${@:2}"; }  # name command...: "name seconds"

: >"$TMP/times"
for r in $(seq 1 "$ROUNDS"); do
  timed rcnav "$BENCH" --n=400 --connectivity=0.1 --reservoirs=30 --precision=float --threads=2 \
    --whole-only=on --repetitions=1 | tee -a "$TMP/times"
  timed rpy env PYTHONPATH="$PP" "$PY" "$D/rpy04_bench.py" seq --n 30 | tee -a "$TMP/times"
  timed rpy_par env PYTHONPATH="$PP" "$PY" "$D/rpy04_bench.py" par --n 30 --workers 2 | tee -a "$TMP/times"
  timed numpy "$PY" "$D/np_esn.py" seq --n 30 --w sparse | tee -a "$TMP/times"
done
"$PY" - "$TMP/times" <<'EOF'
import statistics, sys
t = {}
for line in open(sys.argv[1]):
    name, s = line.split()
    t.setdefault(name, []).append(float(s))
base = statistics.median(t["rcnav"])
print("program   median s   rounds                  ratio to rcnav")
for name, v in t.items():
    print(f"{name:9s} {statistics.median(v):8.2f}   {' '.join(f'{x:.2f}' for x in v):22s}  {statistics.median(v) / base:.1f}x")
EOF
