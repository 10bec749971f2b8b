#!/usr/bin/env bash
# Smoke test of the real `rcnav serve` binary with curl: every route, the bad inputs, a cancel,
# a restart (SIGTERM) that must keep the finished jobs, the bearer token, and the estimate limits. Loopback only, on a
# free port; the server is always stopped and the data folder removed; bounded time (~30 s).
#
#   tests/smoke.sh [path/to/rcnav]        (default: build/server/rcnav, or $RCNAV_BIN)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${1:-${RCNAV_BIN:-$ROOT/build/server/rcnav}}"
PY=/usr/bin/python3
[ -x "$BIN" ] || { echo "smoke: no binary at $BIN" >&2; exit 2; }

WORK="$(mktemp -d /tmp/rcnav-smoke.XXXXXX)"
DATA="$WORK/data"
PID=""
PASS=0
FAIL=0

cleanup() {
  if [ -n "$PID" ] && kill -0 "$PID" 2>/dev/null; then
    kill -TERM "$PID" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$PID" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$PID" 2>/dev/null || true
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT INT TERM

start_server() {  # extra flags...
  : > "$WORK/out"
  "$BIN" serve --host 127.0.0.1 --port 0 --data-dir "$DATA" --workers 1 --job-threads 2 --grace 2 \
    --max-body 65536 --max-robots 8 --max-reservoir 500 "$@" > "$WORK/out" 2>> "$WORK/server.log" &
  PID=$!
  for _ in $(seq 1 100); do
    PORT="$(sed -n 's/^port \([0-9]*\)$/\1/p' "$WORK/out")"
    [ -n "$PORT" ] && break
    kill -0 "$PID" 2>/dev/null || { echo "smoke: server exited"; cat "$WORK/server.log"; exit 1; }
    sleep 0.1
  done
  [ -n "$PORT" ] || { echo "smoke: server did not start"; exit 1; }
  BASE="http://127.0.0.1:$PORT"
}

stop_server() {
  kill -TERM "$PID"
  for _ in $(seq 1 100); do kill -0 "$PID" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$PID" 2>/dev/null; then echo "smoke: server did not stop on SIGTERM"; exit 1; fi
  wait "$PID" || { echo "smoke: server exited with an error"; exit 1; }
  PID=""
}

ok() { PASS=$((PASS + 1)); }
bad() { FAIL=$((FAIL + 1)); echo "FAIL: $*"; }

# req METHOD PATH [BODY] -> sets STATUS and BODY_FILE
AUTH=()
req() {
  local method="$1" path="$2" body="${3-}"
  local args=(-s -o "$WORK/body" -w '%{http_code}' --max-time 10 -X "$method" "${AUTH[@]}")
  if [ -n "$body" ]; then args+=(-H 'Content-Type: application/json' --data-binary "$body"); fi
  STATUS="$(curl "${args[@]}" "$BASE$path" || echo 000)"
}

# jget EXPR: evaluates a Python expression on the last body (as j)
jget() { "$PY" -c "import json,sys; j=json.load(open('$WORK/body')); print($1)"; }

# expect STATUS METHOD PATH [BODY]
expect() {
  local want="$1"; shift
  req "$@"
  if [ "$STATUS" = "$want" ]; then ok; else bad "$1 $2 -> $STATUS (want $want): $(head -c 300 "$WORK/body")"; fi
}

# expect_error STATUS CODE FIELD METHOD PATH [BODY]
expect_error() {
  local want="$1" code="$2" field="$3"; shift 3
  req "$@"
  local got
  got="$("$PY" -c "import json; e=json.load(open('$WORK/body'))['error']; assert set(e)=={'code','message','field'}; print(e['code']+'|'+e['field'])" 2>/dev/null || echo "not an error body")"
  if [ "$STATUS" = "$want" ] && [ "$got" = "$code|$field" ]; then ok; else
    bad "$1 $2 -> $STATUS $got (want $want $code|$field): $(head -c 300 "$WORK/body")"; fi
}

# check PYTHON-CONDITION MESSAGE: on the last body
check() {
  if "$PY" -c "import json,sys; j=json.load(open('$WORK/body')); sys.exit(0 if ($1) else 1)" 2>/dev/null; then ok; else
    bad "$2: $(head -c 300 "$WORK/body")"; fi
}

# wait_job ID -> the final state in STATE
wait_job() {
  local id="$1"
  for _ in $(seq 1 300); do
    req GET "/v1/jobs/$id"
    STATE="$(jget "j['state']")"
    case "$STATE" in succeeded|failed|cancelled) return 0 ;; esac
    sleep 0.1
  done
  bad "job $id did not finish (state $STATE)"
}

submit() {  # BODY -> JOB
  req POST /v1/jobs "$1"
  if [ "$STATUS" = 202 ]; then ok; JOB="$(jget "j['id']")"; else bad "submit -> $STATUS: $(cat "$WORK/body")"; JOB=none; fi
}

start_server
echo "smoke: server on $BASE"

# ---- read-only routes
expect 200 GET /healthz; check "j['status']=='ok'" "healthz"
expect 200 GET /metrics
grep -q '^rcnav_queue_length ' "$WORK/body" && ok || bad "metrics text"
expect 200 GET /v1/openapi.json; check "j['openapi'].startswith('3.') and '/v1/jobs/{id}/result' in j['paths']" "openapi"
expect 200 GET /v1/environments; check "len(j['items'])>0" "environments listed"
ENV="$(jget "j['items'][0]['name']")"
expect 200 GET "/v1/environments/$ENV"; check "len(j['walls'])>0 and 'bounds' in j" "environment geometry"
expect 200 GET /v1/experiments; check "isinstance(j['items'], list)" "experiments listed"
PRESET="$(jget "j['items'][0]['name'] if j['items'] else ''")"
if [ -n "$PRESET" ]; then expect 200 GET "/v1/experiments/$PRESET"; check "'config' in j" "experiment preset"; fi
expect 200 GET /v1/datasets; check "j['total']==0" "no datasets yet"
expect 200 GET /v1/models; check "j['total']==0" "no models yet"
expect 200 GET /v1/jobs; check "j['total']==0 and j['items']==[]" "no jobs yet"

# ---- bad inputs: each gets its status and names the field
expect_error 400 invalid_argument body POST /v1/jobs '{"kind": '
expect_error 400 invalid_argument body POST /v1/jobs '[1]'
expect_error 400 invalid_argument kind POST /v1/jobs '{"kind": "nope"}'
expect_error 400 invalid_argument colour POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"colour\": 1}"
expect_error 400 invalid_argument steps POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"steps\": \"many\"}"
expect_error 400 invalid_argument robots POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"robots\": 0}"
expect_error 422 limit_exceeded robots POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"robots\": 9}"
expect_error 404 not_found environment POST /v1/jobs '{"kind": "simulate", "environment": "atlantis"}'
expect_error 400 invalid_argument environment POST /v1/jobs '{"kind": "simulate", "environment": "../etc/passwd"}'
expect_error 404 not_found dataset POST /v1/jobs '{"kind": "train", "dataset": "ds_missing"}'
expect_error 404 not_found model POST /v1/jobs '{"kind": "evaluate", "model": "mdl_missing", "dataset": "ds_missing"}'
expect_error 404 not_found preset POST /v1/jobs '{"kind": "experiment", "preset": "no_such_preset"}'
BIG="$("$PY" -c "print('{\"kind\": \"simulate\", \"pad\": \"' + 'x' * 70000 + '\"}')")"
expect_error 413 payload_too_large body POST /v1/jobs "$BIG"
expect_error 404 not_found id GET /v1/jobs/job_0000000000000000
expect_error 404 not_found id DELETE /v1/jobs/job_0000000000000000
expect_error 404 not_found id GET /v1/datasets/ds_0
expect_error 404 not_found "" GET /v1/nothing
expect_error 405 method_not_allowed "" PUT /v1/jobs '{}'
expect_error 400 invalid_argument state GET '/v1/jobs?state=done'
expect_error 400 invalid_argument limit GET '/v1/jobs?limit=-1'
expect 404 GET /../CMakeLists.txt
expect 200 GET /; grep -q "<title>rcnav" "$WORK/body" && ok || bad "the web page at /"
expect 404 GET /node_modules/plotly.js-dist-min/package.json
expect 200 GET /healthz  # still alive

# ---- a simulate -> train -> evaluate -> dream chain
submit "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"seed\": 3, \"steps\": 3000}"
SIM="$JOB"; wait_job "$SIM"
[ "$STATE" = succeeded ] && ok || bad "simulate job $STATE: $(cat "$WORK/body")"
expect 200 GET "/v1/jobs/$SIM/result"; check "len(j['datasets'])==1 and len(j['arrays']['trajectories'][0]['x'])>0" "simulate result"
DS="$(jget "j['datasets'][0]")"
expect 200 GET "/v1/datasets/$DS"; check "j['meta']['steps']==3000" "dataset meta"
expect 200 GET /v1/datasets; check "j['total']==1" "one dataset"

submit "{\"kind\": \"train\", \"dataset\": \"$DS\", \"reservoir\": {\"size\": 60, \"seed\": 2}, \"washout\": 50, \"end\": 2000, \"readout\": {\"cv\": null, \"ridge\": {\"lambda\": 0.0001}}}"
TRAIN="$JOB"; wait_job "$TRAIN"
[ "$STATE" = succeeded ] && ok || bad "train job $STATE: $(cat "$WORK/body")"
check "j['metrics']['train_nmse'] >= 0 and j['metrics']['lambda'] == 0.0001 and not j['metrics']['cross_validated']" "train metrics (fixed λ from readout.ridge.lambda)"
check "j['estimate']['ridge_solves'] == 1 and j['estimate']['reservoir_unit_steps'] == 60 * 2000 and j['request']['readout']['precision'] == 'double'" "train estimate and canonical request"
MODEL="$(jget "j['metrics']['model']")"
expect_error 400 invalid_argument lambda POST /v1/jobs "{\"kind\": \"train\", \"dataset\": \"$DS\", \"lambda\": 0.001}"
grep -q 'readout.ridge.lambda' "$WORK/body" && ok || bad "the old lambda field names its new place: $(cat "$WORK/body")"
expect_error 422 limit_exceeded readout.cv.lambda_count POST /v1/jobs "{\"kind\": \"train\", \"dataset\": \"$DS\", \"readout\": {\"cv\": {\"lambda_count\": 4000000}}}"
expect 200 GET "/v1/models/$MODEL"; check "j['meta']['reservoir']['size']==60" "model meta"
expect_error 422 limit_exceeded reservoir.size POST /v1/jobs "{\"kind\": \"train\", \"dataset\": \"$DS\", \"reservoir\": {\"size\": 501}}"
expect_error 400 invalid_argument reservoir.sise POST /v1/jobs "{\"kind\": \"train\", \"dataset\": \"$DS\", \"reservoir\": {\"sise\": 5}}"

submit "{\"kind\": \"evaluate\", \"model\": \"$MODEL\", \"dataset\": \"$DS\", \"begin\": 2000, \"broken_sensors\": [3, 4]}"
EVAL="$JOB"; wait_job "$EVAL"
[ "$STATE" = succeeded ] && ok || bad "evaluate job $STATE: $(cat "$WORK/body")"
check "j['metrics']['nmse'] >= 0 and j['metrics']['broken_sensors']==[3,4]" "evaluate metrics"
expect 200 GET "/v1/jobs/$EVAL/result"; check "'path' in j['arrays']" "evaluate arrays"

# the default model feeds nothing back: dreaming it is refused with the reason
expect_error 422 unprocessable model POST /v1/jobs "{\"kind\": \"dream\", \"model\": \"$MODEL\", \"dataset\": \"$DS\"}"
grep -q 'feedback' "$WORK/body" && ok || bad "the refusal says why: $(cat "$WORK/body")"
submit "{\"kind\": \"train\", \"dataset\": \"$DS\", \"reservoir\": {\"size\": 60, \"seed\": 2, \"feedback\": true}, \"washout\": 50, \"end\": 2000, \"readout\": {\"cv\": null, \"ridge\": {\"lambda\": 0.0001}}}"
wait_job "$JOB"
[ "$STATE" = succeeded ] && ok || bad "feedback train job $STATE: $(cat "$WORK/body")"
FB_MODEL="$(jget "j['metrics']['model']")"
submit "{\"kind\": \"dream\", \"model\": \"$FB_MODEL\", \"dataset\": \"$DS\", \"prefix\": 500, \"steps\": 300}"
DREAM="$JOB"; wait_job "$DREAM"
[ "$STATE" = succeeded ] && ok || bad "dream job $STATE: $(cat "$WORK/body")"
check "'diverged_at' in j['metrics']" "dream metrics say whether it diverged"
expect 200 GET "/v1/jobs/$DREAM/result"; check "len(j['arrays']['generated']['x_norm'])==300" "dream arrays"

# ---- cancel a long job
expect_error 422 limit_exceeded steps POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"steps\": 1000000, \"robots\": 3}"
submit "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"steps\": 1000000}"
LONG="$JOB"
for _ in $(seq 1 50); do req GET "/v1/jobs/$LONG"; [ "$(jget "j['state']")" = running ] && break; sleep 0.1; done
expect 202 DELETE "/v1/jobs/$LONG"
wait_job "$LONG"
[ "$STATE" = cancelled ] && ok || bad "cancelled job is $STATE"
expect_error 409 conflict id DELETE "/v1/jobs/$LONG"
expect 200 GET '/v1/jobs?state=succeeded&limit=2'; check "j['total']==5 and len(j['items'])==2 and j['next_offset']==2" "paging"

# ---- restart: finished jobs, results, datasets and models are kept; then the token
stop_server
start_server --token smoke-token
expect 401 GET /v1/jobs
expect 200 GET /healthz
AUTH=(-H "Authorization: Bearer smoke-token")
expect 200 GET "/v1/jobs/$SIM"; check "j['state']=='succeeded'" "simulate job kept across the restart"
expect 200 GET "/v1/jobs/$EVAL/result"; check "j['metrics']['nmse'] >= 0" "result kept across the restart"
expect 200 GET "/v1/jobs/$LONG"; check "j['state']=='cancelled'" "cancelled job kept"
expect 200 GET /v1/datasets; check "j['total']==1" "dataset kept"
expect 200 GET "/v1/models/$MODEL"
expect 200 GET /v1/jobs; check "j['total']==6" "all jobs kept"
stop_server

# ---- the estimate limits: a job whose estimated work is over --max-job-work is refused, naming the field
start_server --max-job-work 1e9
expect_error 422 limit_exceeded steps POST /v1/jobs "{\"kind\": \"simulate\", \"environment\": \"$ENV\", \"steps\": 100000}"
grep -q 'max-job-work' "$WORK/body" && ok || bad "work limit message: $(cat "$WORK/body")"
stop_server

# ---- a user's dataset: `rcnav dataset import` and POST /v1/datasets agree on its id; a model
# trained on its columns predicts them
DATA2="$WORK/data2"
"$PY" -c "
import math
print('t,u,y')
for i in range(1200): print(f'{i},{math.sin(i*0.05):.17g},{math.sin((i+1)*0.05):.17g}')" > "$WORK/sine.csv"
CLI_OUT="$("$BIN" dataset import "$WORK/sine.csv" --data-dir "$DATA2" --inputs u --outputs y 2>&1)"
TABLE="${CLI_OUT%% *}"
case "$CLI_OUT" in ds_*" imported: 1200 rows, columns t, u, y") ok ;; *) bad "dataset import: $CLI_OUT" ;; esac
DATA="$DATA2" start_server
"$BIN" dataset import "$WORK/sine.csv" --data-dir "$DATA2" > "$WORK/lock.txt" 2>&1 && bad "import beside a running server" ||
  { grep -q "in use by another rcnav serve" "$WORK/lock.txt" && ok || bad "lock message: $(cat "$WORK/lock.txt")"; }
expect 200 GET "/v1/datasets/$TABLE"; check "j['meta']['kind']=='table' and j['meta']['inputs']==['u']" "imported table"
STATUS="$(curl -s -o "$WORK/body" -w '%{http_code}' -X POST -H 'Content-Type: text/csv' --data-binary @"$WORK/sine.csv" \
  "$BASE/v1/datasets?inputs=u&outputs=y")"
[ "$STATUS" = 200 ] && ok || bad "re-upload -> $STATUS: $(cat "$WORK/body")"
check "j['id']=='$TABLE' and j['created']==False" "the upload finds the imported table by its content"
submit "{\"kind\": \"train\", \"dataset\": \"$TABLE\", \"reservoir\": {\"size\": 30, \"seed\": 1}, \"washout\": 20, \"end\": 900}"
wait_job "$JOB"; check "j['state']=='succeeded'" "train on the table"
TMODEL="$(jget "j['metrics']['model']")"
TNMSE="$(jget "repr(j['metrics']['train_nmse'])")"
submit "{\"kind\": \"evaluate\", \"model\": \"$TMODEL\", \"dataset\": \"$TABLE\", \"begin\": 900}"
wait_job "$JOB"; check "j['state']=='succeeded' and j['metrics']['nmse'] < 1e-3" "evaluate on the table"
curl -s -o "$WORK/table.npz" "$BASE/v1/datasets/$TABLE/download"
"$PY" -c "
import numpy as np, json, sys
z = np.load('$WORK/table.npz'); v = z['values']; m = json.loads(bytes(z['meta']))
sys.exit(0 if v.shape == (1200, 3) and m['columns'] == ['t', 'u', 'y'] and abs(v[7, 1] - np.sin(0.35)) < 1e-15 else 1)" && ok ||
  bad "download is not the table numpy reads"
stop_server
# the same job from the command line, on the stored table and on the file itself: the same numbers
CLI_TRAIN="$("$BIN" train "$TABLE" --data-dir "$DATA2" --reservoir '{"size": 30, "seed": 1}' --washout 20 --end 900 --quiet 2>&1)"
echo "$CLI_TRAIN" > "$WORK/body"
check "repr(j['train_nmse']) == '$TNMSE'" "rcnav train gives the train job's numbers bit for bit"
CLI_MODEL="$(jget "j['model']")"
CLI_EVAL="$("$BIN" evaluate "$CLI_MODEL" "$WORK/sine.csv" --import-inputs u --import-outputs y --data-dir "$DATA2" --begin 900 --quiet 2>&1)" &&
  bad "evaluate takes no import flags" || ok
"$BIN" evaluate "$CLI_MODEL" "$TABLE" --data-dir "$DATA2" --begin 900 --quiet --out "$WORK/ev.json" > "$WORK/cli.txt" 2>&1
head -1 "$WORK/cli.txt" > "$WORK/body"; check "j['nmse'] < 1e-3" "rcnav evaluate on the table"
"$PY" -c "import json; d = json.load(open('$WORK/ev.json')); assert len(d['arrays']['predicted']['y']) == 199" && ok ||
  bad "rcnav evaluate --out writes the result (rows 900..1199 less 100 warm-up steps and the last)"
"$BIN" dream "$CLI_MODEL" "$TABLE" --data-dir "$DATA2" --quiet > "$WORK/cli.txt" 2>&1 && bad "dream without feedback" ||
  { grep -q "cannot dream" "$WORK/cli.txt" && ok || bad "dream refusal: $(cat "$WORK/cli.txt")"; }
# a sweep from the command line: its leaderboard and the best point's model
echo "{\"dataset\": \"$TABLE\", \"reservoir\": {\"size\": 20, \"seed\": 1}, \"washout\": 20, \"end\": 900,
  \"grid\": {\"spectral_radius\": [0.5, 0.9]}, \"seeds\": 2}" > "$WORK/sweep.json"
"$BIN" sweep "$WORK/sweep.json" --data-dir "$DATA2" --quiet --out "$WORK/sweep_result.json" > "$WORK/cli.txt" 2>&1 &&
  grep -q "^best model: mdl_" "$WORK/cli.txt" && ok || bad "rcnav sweep: $(cat "$WORK/cli.txt")"
"$PY" -c "import json; d = json.load(open('$WORK/sweep_result.json')); b = d['leaderboard']; assert len(b) == 2 and b[0]['nmse']['mean'] <= b[1]['nmse']['mean']" &&
  ok || bad "rcnav sweep --out: the leaderboard"

# an output that cannot be written is refused before the work starts (nothing is trained or stored)
MODELS_BEFORE=$(ls "$DATA2/models" | wc -l)
for args in "sweep $WORK/sweep.json --out $WORK/no_such_dir/r.json" "evaluate $CLI_MODEL $TABLE --out $WORK" \
            "evaluate $CLI_MODEL $TABLE --out $WORK/no_such_dir/ev.json"; do
  # shellcheck disable=SC2086
  "$BIN" $args --data-dir "$DATA2" --quiet > "$WORK/cli.txt" 2>&1 && bad "rcnav $args: accepted" ||
    { grep -q "^error: --out: " "$WORK/cli.txt" && ! grep -q "^best model" "$WORK/cli.txt" && ok ||
      bad "rcnav $args: $(cat "$WORK/cli.txt")"; }
done
[ "$(ls "$DATA2/models" | wc -l)" -eq "$MODELS_BEFORE" ] && ok || bad "a refused --out stored a model"
# an existing writable file is fine whatever its folder (/dev/null)
"$BIN" evaluate "$CLI_MODEL" "$TABLE" --data-dir "$DATA2" --begin 900 --quiet --out /dev/null > "$WORK/cli.txt" 2>&1 &&
  ok || bad "evaluate --out /dev/null: $(cat "$WORK/cli.txt")"

echo "smoke: $PASS passed, $FAIL failed"
[ "$FAIL" -eq 0 ]
