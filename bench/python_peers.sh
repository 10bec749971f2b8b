#!/usr/bin/env bash
# Issue 15's speed benchmark: the rcnav Python package beside ReservoirPy 0.4.2 on the same
# machine, alternated process by process for ROUNDS rounds (docs/PERFORMANCE.md, "Python package
# beside ReservoirPy 0.4.2"):
#
#   bash bench/python_peers.sh RCNAV_PYTHONPATH PEERS_DIR [ROUNDS] [--quick] [--no-par]
#                              [--size N] [--keep DIR]
#
# RCNAV_PYTHONPATH is the folder holding the built package (build/python: rcnav/ with its
# _rcnav extension; nothing is built here). PEERS_DIR holds reservoirpy-0.4.2.tar.gz,
# joblib-1.5.3.tar.gz and drivers/ (its README): the tarballs are unpacked into a temporary
# folder and run from there with Debian's /usr/bin/python3 (python3-numpy, python3-scipy,
# python3-dill, python3-tqdm) and the peers' compat shim; nothing of them enters the project.
#
# Each round runs, one after the other, as whole processes (timed from outside too):
#   fit_rcnav      bench/python/mg_fit_generate.py: Mackey-Glass, N = 500, a new model fitted on
#                  10,000 teacher-forced steps and generating 1,000, 5 times in the process
#   fit_rpy        bench/python/rpy_fit_generate.py: the same with ReservoirPy (Reservoir >> Ridge
#                  with the readout fed back; model.run(iters=1000)), 5 times in the process
#   sweep_rcnav    bench/python/mg_sweep48.py: 48 trials (4 spectral radii x 4 leak rates x
#                  3 seeds, N = 500, λ by 3-fold CV over 4 values, one-step and 500-step
#                  free-run NMSE) in one rcnav.sweep call
#   sweep_rpy      bench/peers/mg_sweep_rpy.py: the same trials with ReservoirPy, a Python loop
#   sweep_rpy_par  the same in 2 processes (joblib's loky; skipped with --no-par)
# then prints, per program, the in-process seconds (the median of a round's repetitions for the
# fits; the sweep call, or the ReservoirPy process minus its imports), the whole-process seconds,
# their medians over rounds and the ratios to rcnav's, and the sweep's best points side by side.
# --quick: 1 round, 2 repetitions of the fit, a 4-trial sweep (a smoke check, about 30 s).
# --size N: the sweep's N (default 500). --keep DIR: keep every output there.
set -euo pipefail
usage="usage: bench/python_peers.sh RCNAV_PYTHONPATH PEERS_DIR [ROUNDS] [--quick] [--no-par] [--size N] [--keep DIR]"
POS=()
QUICK=0
PAR=1
SIZE=500
KEEP=
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) QUICK=1; shift ;;
    --no-par) PAR=0; shift ;;
    --size) SIZE="${2:?$usage}"; shift 2 ;;
    --keep) KEEP="${2:?$usage}"; shift 2 ;;
    -h|--help) echo "$usage"; exit 0 ;;
    --*) echo "python_peers: unknown flag $1" >&2; echo "$usage" >&2; exit 2 ;;
    *) POS+=("$1"); shift ;;
  esac
done
[ ${#POS[@]} -ge 2 ] && [ ${#POS[@]} -le 3 ] || { echo "$usage" >&2; exit 2; }
RPP=$(cd "${POS[0]}" && pwd)
PEERS="${POS[1]}"
ROUNDS="${POS[2]:-3}"
[[ "$ROUNDS" =~ ^[1-9][0-9]*$ ]] || { echo "python_peers: ROUNDS must be a positive integer" >&2; exit 2; }
[[ "$SIZE" =~ ^[1-9][0-9]*$ ]] || { echo "python_peers: --size must be a positive integer" >&2; exit 2; }
PY=/usr/bin/python3
HERE=$(cd "$(dirname "$0")" && pwd)
ls "$RPP"/rcnav/_rcnav*.so >/dev/null 2>&1 || { echo "python_peers: no rcnav/_rcnav*.so under $RPP (build the _rcnav target)" >&2; exit 2; }
for f in reservoirpy-0.4.2.tar.gz joblib-1.5.3.tar.gz drivers/compat04/sitecustomize.py drivers/rpy04_compat.py; do
  [ -e "$PEERS/$f" ] || { echo "python_peers: $PEERS/$f missing" >&2; exit 2; }
done
for f in python/mg_fit_generate.py python/rpy_fit_generate.py python/fit_generate_workload.py python/mg_sweep48.py peers/mg_sweep_rpy.py peers/mg_sweep_common.py; do
  [ -e "$HERE/$f" ] || { echo "python_peers: bench/$f missing" >&2; exit 2; }
done
REP_RCNAV=5
REP_RPY=5
SWEEP_FLAGS=()
if [ "$QUICK" = 1 ]; then
  ROUNDS=1; REP_RCNAV=2; REP_RPY=2; SWEEP_FLAGS=(--quick)
fi

. "$HERE/peers_lib.sh"
peers_unpack "$HERE/python" "$HERE/peers"

# the series both fit benchmarks read, and the sweep's spec (its series in rcnav's dataset-file layout)
PYTHONPATH="$RPP" "$PY" "$HERE/python/mg_fit_generate.py" --repeats 1 --save-series "$TMP/mg.npy" >"$TMP/probe.out"
PYTHONPATH="$RPP" "$PY" "$HERE/python/mg_sweep48.py" --write-spec "$TMP/sweep" --size "$SIZE" "${SWEEP_FLAGS[@]}" >"$TMP/spec.out"
echo "python_peers: $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); rcnav from $RPP"
echo "  fit + generate: N = 500, 10000 + 1000 steps ($REP_RCNAV / $REP_RPY repetitions per process); sweep: $(cut -d' ' -f2- "$TMP/spec.out"), N = $SIZE; $ROUNDS rounds"

timed() { peers_timed "$1 $2" "$TMP/$1.$2.out" "${@:3}"; }  # name round command...: "name round seconds"

: >"$TMP/times"
for r in $(seq 1 "$ROUNDS"); do
  echo "round $r (load $(cut -d' ' -f1 /proc/loadavg))"
  timed fit_rcnav "$r" env PYTHONPATH="$RPP" "$PY" "$HERE/python/mg_fit_generate.py" --repeats "$REP_RCNAV" | tee -a "$TMP/times"
  timed fit_rpy "$r" env PYTHONPATH="$PP" "$PY" "$HERE/python/rpy_fit_generate.py" "$TMP/mg.npy" --repeats "$REP_RPY" | tee -a "$TMP/times"
  timed sweep_rcnav "$r" env PYTHONPATH="$RPP" "$PY" "$HERE/python/mg_sweep48.py" "$TMP/sweep/spec.json" | tee -a "$TMP/times"
  timed sweep_rpy "$r" env PYTHONPATH="$PP" "$PY" "$HERE/peers/mg_sweep_rpy.py" "$TMP/sweep/spec.json" | tee -a "$TMP/times"
  if [ "$PAR" = 1 ]; then
    timed sweep_rpy_par "$r" env PYTHONPATH="$PP" "$PY" "$HERE/peers/mg_sweep_rpy.py" "$TMP/sweep/spec.json" --workers 2 | tee -a "$TMP/times"
  fi
done
echo "done (load $(cut -d' ' -f1-3 /proc/loadavg))"
if [ -n "$KEEP" ]; then
  mkdir -p "$KEEP"
  cp "$TMP"/*.out "$TMP"/times "$TMP/sweep/spec.json" "$KEEP"/
fi
"$PY" - "$TMP" <<'EOF'
import glob, json, os, statistics, sys
tmp = sys.argv[1]
wall, inproc, extra = {}, {}, {}
for line in open(tmp + "/times"):
    name, r, s = line.split()
    wall.setdefault(name, []).append(float(s))
    text = open(f"{tmp}/{name}.{r}.out").read().splitlines()
    res = [json.loads(l)["result"] for l in text if l.startswith('{"result"')]
    summ = [json.loads(l)["summary"] for l in text if l.startswith('{"summary"')]
    if name.startswith("fit_"):
        v = res[0]["median_s"]["total"]
        extra.setdefault(name, []).append(res[0])
    elif name == "sweep_rcnav":
        v = res[0]["median_s"]
    else:  # ReservoirPy's sweep process minus its imports
        v = summ[0]["timings_s"]["total"] - summ[0]["timings_s"]["import"]
    inproc.setdefault(name, []).append(v)
    if summ:
        extra[name] = summ[0]
med = statistics.median
fmt = lambda v: " ".join(f"{x:.3f}" for x in v)
for group, base in (("fit", "fit_rcnav"), ("sweep", "sweep_rcnav")):
    names = [n for n in wall if n.startswith(group + "_")]
    print(f"\n{group}: program    in-process s: median (rounds)       ratio  | whole process s: median (rounds)      ratio")
    for n in names:
        print(f"  {n:14s} {med(inproc[n]):8.3f} ({fmt(inproc[n]):22s}) {med(inproc[n]) / med(inproc[base]):6.1f}x | "
              f"{med(wall[n]):8.3f} ({fmt(wall[n]):22s}) {med(wall[n]) / med(wall[base]):6.1f}x")
for n in ("fit_rcnav", "fit_rpy"):
    rs = extra[n]
    parts = {k: med(r["median_s"][k] for r in rs) for k in ("build", "fit", "generate")}
    print(f"{n}: parts (median over rounds) build {parts['build']:.4f} s, fit {parts['fit']:.4f} s, generate {parts['generate']:.4f} s;"
          f" dream NMSE {rs[-1]['nmse']:.3g} over {rs[-1]['steps']} steps, {rs[-1]['nmse_200']:.3g} over 200")
g = lambda x: f"{x:.3g}"
print("\nsweep (last round): program   median one-step  median free-run  median λ  best by one-step NMSE  |  best by free-run NMSE")
for n in (k for k in wall if k.startswith("sweep_")):
    s = extra[n]
    b, f = s["best_one_step"], s["best_free_run"]
    p = lambda q: "ρ %g, a %g" % (q["params"]["spectral_radius"], q["params"]["leak_rate"])
    print(f"  {n:14s} {g(s['median_one_step_nmse']):>10s} {g(s['median_free_run_nmse']):>16s} {g(s['median_lambda']):>10s}   "
          f"{p(b)}: {g(b['one_step_nmse'])}  |  {p(f)}: {g(f['free_run_nmse'])} ± {g(f['free_run_nmse_std'])}")
EOF
