#!/usr/bin/env bash
# Strong scaling of `rcnav sweep` over MPI on this machine (docs/scaling.md): the same sweep as
#   one   1 rank  x 1 thread
#   t2    1 rank  x 2 threads
#   r2    2 ranks x 1 thread   (mpirun -np 2)
# alternated for ROUNDS rounds (the machine is shared: medians of side-by-side runs). Each run's
# time is the sweep's own wall time (run.json, without mpirun's start-up) and the whole process's;
# every run's result.json is checked to be the same bytes. Also prints, from the 2-rank runs'
# run.json, the bytes rank 0 received per trial and each rank's busy share of the wall time.
# usage: bench/mpi_scaling.sh RCNAV_BINARY [ROUNDS] [SIZE] [POINTS_PER_AXIS]
set -euo pipefail
RCNAV=$(realpath "$1")
ROUNDS=${2:-3}
SIZE=${3:-300}
AXIS=${4:-8}
WORK=$(mktemp -d /tmp/rcnav-mpi-scaling.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
"$RCNAV" dataset task mackey_glass --length 5000 --seed 1 --data-dir data > ds.txt
DS=$(grep -o 'ds_[0-9a-f]*' ds.txt | head -1)
cat > sweep.json <<EOF
{"kind": "sweep", "dataset": "$DS", "inputs": [], "outputs": ["x"], "reservoir": {"size": $SIZE, "feedback": true},
 "end": 4000, "scores": ["free_run_nmse", "one_step_nmse"], "horizon": 500,
 "grid": {"spectral_radius": {"from": 0.7, "to": 1.2, "num": $AXIS}, "leak_rate": {"from": 0.2, "to": 1, "num": $AXIS}},
 "seeds": 2}
EOF
echo "sweep: N = $SIZE, $((AXIS * AXIS)) points x 2 seeds, Mackey-Glass 4000 training rows, 1000 test rows"
run() {  # run NAME: one timed run into out_NAME_ROUND
  local name=$1 out="out_${1}_$2" t0 t1
  t0=$(date +%s.%N)
  case $name in
    one) "$RCNAV" sweep sweep.json --data-dir data --out "$out" --quiet --top 0 --threads 1 > /dev/null ;;
    t2) "$RCNAV" sweep sweep.json --data-dir data --out "$out" --quiet --top 0 --threads 2 > /dev/null ;;
    r2) mpirun -np 2 --oversubscribe "$RCNAV" sweep sweep.json --data-dir data --out "$out" --quiet --top 0 --threads 1 > /dev/null ;;
  esac
  t1=$(date +%s.%N)
  echo "$name $2 $(/usr/bin/python3 -c "import json; print(json.load(open('$out/run.json'))['wall_seconds'])") $(/usr/bin/python3 -c "print($t1 - $t0)")" >> times.txt
  cmp -s "$out/result.json" out_one_1/result.json 2> /dev/null || [ "$name$2" = one1 ] ||
    { echo "result.json of $out differs from out_one_1" >&2; exit 1; }
}
for r in $(seq 1 "$ROUNDS"); do
  run one "$r"
  run t2 "$r"
  run r2 "$r"
  echo "round $r: $(grep " $r " times.txt | awk '{printf "%s %.2f s  ", $1, $3}')"
done
/usr/bin/python3 - "$ROUNDS" <<'EOF'
import json, statistics, sys
rounds = int(sys.argv[1])
rows = [l.split() for l in open("times.txt")]
med = {n: (statistics.median(float(r[2]) for r in rows if r[0] == n), statistics.median(float(r[3]) for r in rows if r[0] == n))
       for n in ("one", "t2", "r2")}
print(f"\nmedians of {rounds} rounds (sweep wall s, whole process s):")
for n, label in (("one", "1 rank x 1 thread"), ("t2", "1 rank x 2 threads"), ("r2", "2 ranks x 1 thread")):
    print(f"  {label:20s} {med[n][0]:8.2f} {med[n][1]:8.2f}")
print(f"2 ranks x 1 thread vs 1 rank x 2 threads: {med['r2'][0] / med['t2'][0]:.3f} (sweep wall), "
      f"{med['r2'][1] / med['t2'][1]:.3f} (whole process)")
print(f"2-rank efficiency T(1 x 1) / (2 T(2 x 1)): {med['one'][0] / (2 * med['r2'][0]):.3f} (sweep wall), "
      f"{med['one'][1] / (2 * med['r2'][1]):.3f} (whole process)")
print(f"2-thread efficiency T(1 x 1) / (2 T(1 x 2)): {med['one'][0] / (2 * med['t2'][0]):.3f} (sweep wall)")
run = json.load(open(f"out_r2_{rounds}/run.json"))
res = json.load(open(f"out_r2_{rounds}/result.json"))
trials = res["metrics"]["trials"]
remote = [u for u in run["units"] if u["rank"] != 0]
per_trial = sum(u["message_bytes"] for u in remote) / max(1, sum(1 for _ in remote))
board = {e["point"]: e for e in res["leaderboard"]}
print(f"units (batches): {len(run['units'])}, trials: {trials}; rank 1 computed {len(remote)} units")
points_remote = sum(u["message_bytes"] for u in remote)
print(f"bytes rank 0 received from rank 1: {points_remote} in {len(remote)} messages "
      f"({points_remote / max(1, len(remote)):.0f} per unit, "
      f"{points_remote / max(1, trials * len(remote) / len(run['units'])):.0f} per trial)")
for rk in (0, 1):
    busy = sum(u["seconds"] for u in run["units"] if u["rank"] == rk)
    print(f"rank {rk}: busy {busy:.2f} s of {run['wall_seconds']:.2f} s ({100 * busy / run['wall_seconds']:.1f} %)")
EOF
