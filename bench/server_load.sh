#!/usr/bin/env bash
# The job service under connection load (loopback, wrk): issue 11's two figures, each beside its
# control (the same server with the old fixed pool of 8 HTTP threads, --http-threads 8):
#   1. 64 keep-alive clients polling GET /v1/jobs/{id}: p99 and timeouts (target p99 <= 50 ms, 0 timeouts);
#   2. GET /healthz while 16 half-sent requests are held open by a slow client that sends one more
#      header byte every 2 s (so the read timeout never fires): p99 (target <= 50 ms).
# Each figure is measured for the new default and the control alternately, ROUNDS times, and the
# medians are printed. Starts its own servers on free ports with temporary data folders.
#
#   bench/server_load.sh [path/to/rcnav] [seconds=10] [rounds=3]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${1:-$ROOT/build/server/rcnav}"
SECS="${2:-10}"
ROUNDS="${3:-3}"
PY=/usr/bin/python3
WORK="$(mktemp -d /tmp/rcnav-load.XXXXXX)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  rm -rf "$WORK"
}
trap cleanup EXIT INT TERM

start() {  # NAME FLAGS... -> PORT_<NAME>, JOB_<NAME>
  local name="$1"; shift
  "$BIN" serve --port 0 --data-dir "$WORK/$name" --quiet --workers 1 --job-threads 1 "$@" > "$WORK/$name.out" 2> "$WORK/$name.log" &
  PIDS+=($!)
  local port=""
  for _ in $(seq 1 100); do port="$(sed -n 's/^port \([0-9]*\)$/\1/p' "$WORK/$name.out")"; [ -n "$port" ] && break; sleep 0.1; done
  local id
  id="$(curl -s -X POST -H 'Content-Type: application/json' -d '{"kind": "simulate", "environment": "e1", "steps": 1000}' \
    "http://127.0.0.1:$port/v1/jobs" | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
  for _ in $(seq 1 100); do curl -s "http://127.0.0.1:$port/v1/jobs/$id" | grep -q '"state":"succeeded"' && break; sleep 0.1; done
  eval "PORT_$name=$port JOB_$name=$id"
}

# holds N half-sent requests to PORT for SECONDS, one more header byte every 2 s
slow_client() {
  "$PY" - "$@" <<'PYEOF'
import socket, sys, time
port, n, secs = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
socks = []
for _ in range(n):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(b"GET /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: a")
    socks.append(s)
t0 = time.time()
while time.time() - t0 < secs:
    time.sleep(2)
    for s in socks:
        try:
            s.sendall(b"a")
        except OSError:
            pass
PYEOF
}

run_wrk() {  # CONNECTIONS URL -> the RESULT line
  wrk -t 2 -c "$1" -d "${SECS}s" --timeout 2s --latency -s "$ROOT/bench/server_load.lua" "$2" | grep '^RESULT' | sed 's/^RESULT //'
}

start new                       # the defaults (--http-threads 128, started on demand)
start old --http-threads 8      # control: the old fixed pool size

field() { echo "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

declare -A P99 TIMEOUTS
for r in $(seq 1 "$ROUNDS"); do
  for name in new old; do
    port="PORT_$name"; job="JOB_$name"
    line="$(run_wrk 64 "http://127.0.0.1:${!port}/v1/jobs/${!job}")"
    echo "round $r, $name, 64 keep-alive clients, GET /v1/jobs/{id}: $line"
    P99[poll_$name]+="$(field "$line" p99_ms) "
    TIMEOUTS[poll_$name]+="$(field "$line" timeouts) "
    slow_client "${!port}" 16 $((SECS + 3)) &
    SLOW=$!
    sleep 1
    line="$(run_wrk 4 "http://127.0.0.1:${!port}/healthz")"
    kill "$SLOW" 2>/dev/null || true; wait "$SLOW" 2>/dev/null || true
    echo "round $r, $name, /healthz with 16 half-sent requests open: $line"
    P99[slow_$name]+="$(field "$line" p99_ms) "
    TIMEOUTS[slow_$name]+="$(field "$line" timeouts) "
  done
done
echo
echo "medians over $ROUNDS rounds (p99 ms / timeouts per run):"
for k in poll slow; do
  for name in new old; do
    p="$(echo ${P99[${k}_$name]} | tr ' ' '\n' | median)"
    t="$(echo ${TIMEOUTS[${k}_$name]} | tr ' ' '\n' | median)"
    label="$([ "$k" = poll ] && echo '64 keep-alive clients, GET /v1/jobs/{id}' || echo '/healthz, 16 half-sent requests open')"
    echo "  $label, $([ "$name" = new ] && echo 'default (--http-threads 128)' || echo 'control (--http-threads 8)'): p99 $p ms, timeouts $t"
  done
done
