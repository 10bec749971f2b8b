#!/usr/bin/env bash
# MPI runs of rcnav (docs/scaling.md), on 2 ranks of this machine (`mpirun -np 2 --oversubscribe`):
#   1. a small sweep and a small reproduction give the same bytes as the run without MPI
#      (sweep: result.json and model/; reproduce: REPORT.md, results/, figures/);
#   2. a rank whose unit throws ends the run with a message naming the rank and the unit;
#   3. a rank that is killed ends the run (no hang) with the units in flight named, and the
#      run resumed from its journal (--resume DIR) gives the same final bytes;
#   4. `rcnav serve --sweep-launcher 'mpirun -np 2'`: a sweep job's result equals the one-process
#      run, its partial leaderboard shows while it runs, cancel ends the launched ranks.
# usage: tests/mpi.sh RCNAV_BINARY WORK_DIR
set -euo pipefail
RCNAV=$(realpath "$1")
WORK=$2
rm -rf "$WORK" && mkdir -p "$WORK" && cd "$WORK"
if [ "$(id -u)" -eq 0 ]; then  # CI runs as root: Open MPI refuses that unless told
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
MPIRUN=(timeout 300 mpirun -np 2 --oversubscribe)
fail() { echo "mpi test: FAILED: $*" >&2; exit 1; }
same() {  # same A B PATH...: every PATH identical under A and B
  local a=$1 b=$2
  shift 2
  for p in "$@"; do diff -r "$a/$p" "$b/$p" >/dev/null || fail "$a/$p and $b/$p differ"; done
}

"$RCNAV" dataset task mackey_glass --length 3000 --seed 1 --data-dir data > ds.txt
DS=$(grep -o 'ds_[0-9a-f]*' ds.txt | head -1)
cat > sweep.json <<EOF
{"kind": "sweep", "dataset": "$DS", "inputs": [], "outputs": ["x"], "reservoir": {"size": 120, "feedback": true},
 "end": 2000, "scores": ["free_run_nmse", "one_step_nmse"], "horizon": 300,
 "grid": {"spectral_radius": [0.8, 0.9, 1.0, 1.1], "leak_rate": {"from": 0.2, "to": 1, "num": 5}}, "seeds": 2}
EOF

echo "mpi test: sweep, 1 process and 2 ranks"
"$RCNAV" sweep sweep.json --data-dir data --out one --quiet --top 1 > /dev/null
"${MPIRUN[@]}" "$RCNAV" sweep sweep.json --data-dir data --out two --quiet --top 1 --threads 1 > /dev/null
same one two result.json model config.json
/usr/bin/python3 - <<'EOF' || fail "two/run.json: both ranks should have computed batches"
import json
run = json.load(open("two/run.json"))
assert run["ranks"] == 2 and {u["rank"] for u in run["units"]} == {0, 1}, run["units"]
assert len(json.load(open("two/result.json"))["leaderboard"]) == 20
EOF

echo "mpi test: reproduction, 1 process and 2 ranks"
ONLY=(--only localisation_e4,map_e4_targets_colour,path_e4 --max-runs 2)
"$RCNAV" reproduce --out rep1 "${ONLY[@]}" --quiet > /dev/null
"${MPIRUN[@]}" "$RCNAV" reproduce --out rep2 "${ONLY[@]}" --quiet --threads 1 > /dev/null
same rep1 rep2 REPORT.md results figures
grep -q "2 MPI ranks" rep2/TIMINGS.md || fail "rep2/TIMINGS.md does not name the ranks"

echo "mpi test: a unit that throws on a rank"
set +e
RCNAV_FAULT_UNIT=3:throw "${MPIRUN[@]}" -x RCNAV_FAULT_UNIT "$RCNAV" sweep sweep.json --data-dir data --out thrown \
  --quiet --threads 1 > thrown.out 2> thrown.err
rc=$?
set -e
[ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "a failing unit: exit code $rc (0 = not failed, 124 = hung)"
grep -Eq "error: rank [01] failed on unit 3 \(batch 3: .*\): RCNAV_FAULT: an injected failure of unit 3" thrown.err ||
  { cat thrown.err >&2; fail "the failure message does not name the rank and the unit"; }

echo "mpi test: a rank killed, then the run resumed"
set +e
RCNAV_FAULT_RANK=1:1:kill "${MPIRUN[@]}" -x RCNAV_FAULT_RANK "$RCNAV" sweep sweep.json --data-dir data --out killed \
  --quiet --threads 1 > killed.out 2> killed.err
rc=$?
set -e
[ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "a killed rank: exit code $rc (0 = not failed, 124 = hung)"
grep -q "rank 1 on unit" killed.err || { cat killed.err >&2; fail "rank 0 did not name the unit in flight on rank 1"; }
[ ! -e killed/result.json ] || fail "a killed run wrote result.json"
head -1 killed/journal.jsonl | grep -q '"journal":"rcnav units"' || fail "no journal header in killed/journal.jsonl"
"$RCNAV" sweep --resume killed --data-dir data --quiet --top 1 > /dev/null
same one killed result.json model
# and a reproduction killed on rank 1, resumed over 2 ranks
set +e
RCNAV_FAULT_RANK=1:1:kill "${MPIRUN[@]}" -x RCNAV_FAULT_RANK "$RCNAV" reproduce --out rep3 "${ONLY[@]}" --quiet \
  --threads 1 > rep3.out 2> rep3.err
rc=$?
set -e
[ $rc -ne 0 ] && [ $rc -ne 124 ] || fail "a killed reproduction: exit code $rc"
"${MPIRUN[@]}" "$RCNAV" reproduce --resume rep3 "${ONLY[@]}" --quiet --threads 1 > /dev/null
same rep1 rep3 REPORT.md results figures

echo "mpi test: the service hands sweep jobs to a two-rank launcher"
mkdir srv && cp -r data/datasets data/rcnav.db srv/
PORT=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$RCNAV" serve --data-dir srv --port "$PORT" --quiet --workers 1 \
  --sweep-launcher "mpirun -np 2 --oversubscribe" > serve.log 2>&1 &
SERVER=$!
trap 'kill $SERVER 2>/dev/null || true' EXIT
timeout 120 /usr/bin/python3 - "$PORT" "$WORK" <<'EOF' || { cat serve.log >&2; fail "the launched sweep jobs"; }
import json, subprocess, sys, time, urllib.error, urllib.request
port, work = sys.argv[1], sys.argv[2]
base = f"http://127.0.0.1:{port}"
def call(method, path, body=None):
    req = urllib.request.Request(base + path, method=method, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null")
def wait(job, states, limit=100):
    t0 = time.time()
    while time.time() - t0 < limit:
        st, j = call("GET", f"/v1/jobs/{job}")
        if j["state"] in states:
            return j
        time.sleep(0.1)
    raise SystemExit(f"job {job} not {states} after {limit} s: {j}")
for _ in range(100):
    try:
        call("GET", "/healthz")
        break
    except Exception:
        time.sleep(0.1)
request = json.load(open("sweep.json"))
st, j = call("POST", "/v1/jobs", request)
assert st == 202, (st, j)
done = wait(j["id"], ("succeeded", "failed"))
assert done["state"] == "succeeded", done
assert done["metrics"]["launched"]["ranks"] == 2, done["metrics"]
st, res = call("GET", f"/v1/jobs/{j['id']}/result")
model = res["metrics"]["best"].pop("model")
assert call("GET", f"/v1/models/{model}")[0] == 200
res["metrics"].pop("launched")
res.pop("job", None)
for e in res["leaderboard"]:
    assert e["cost"].pop("wall_seconds") > 0
assert res == json.load(open("one/result.json")), "the launched sweep differs from the one-process run"
# cancel: a larger sweep, cancelled once its first batches are in; the launcher's processes end
big = dict(request, reservoir={"size": 400, "feedback": True}, seeds=4,
           grid={"spectral_radius": {"from": 0.5, "to": 1.2, "num": 10}, "leak_rate": {"from": 0.1, "to": 1, "num": 10}})
st, j = call("POST", "/v1/jobs", big)
assert st == 202, (st, j)
t0 = time.time()
while call("GET", f"/v1/jobs/{j['id']}/partial")[0] != 200:
    assert time.time() - t0 < 60, "no partial leaderboard from the launched sweep"
    time.sleep(0.1)
st, part = call("GET", f"/v1/jobs/{j['id']}/partial")
assert 0 < part["trials_done"] < part["trials"], part
call("DELETE", f"/v1/jobs/{j['id']}")
assert wait(j["id"], ("cancelled", "failed", "succeeded"), 30)["state"] == "cancelled"
left = []
for _ in range(100):
    left = subprocess.run(["pgrep", "-f", f"{work}/srv/launched"], capture_output=True, text=True).stdout.split()
    if not left:
        break
    time.sleep(0.1)
assert not left, f"processes of the cancelled launch are left: {left}"
print("mpi test: launched sweeps give the one-process result; cancel ends the ranks")
EOF
kill $SERVER 2>/dev/null && wait $SERVER 2>/dev/null || true
trap - EXIT

echo "mpi test: a resume of another request is refused"
sed 's/"seeds": 2/"seeds": 3/' sweep.json > killed/config.json
set +e
"$RCNAV" sweep --resume killed --data-dir data --quiet > other.out 2> other.err
rc=$?
set -e
[ $rc -eq 1 ] && grep -q "written by another run" other.err || { cat other.err >&2; fail "a mismatched resume was not refused"; }
echo "mpi test: all passed"
