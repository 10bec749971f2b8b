#!/usr/bin/env bash
# The job service under connection load (loopback): issue 11's two figures, each beside its
# control (the same server with the old fixed pool size, --http-threads 8):
#   1. 64 keep-alive clients polling GET /v1/jobs/{id}, each every 50 ms (bench/paced_clients.py):
#      p99 and timeouts (target p99 <= 50 ms, 0 timeouts);
#   2. GET /healthz from 8 such clients while 16 half-sent requests are held open by a slow client
#      that sends one more header byte every 2 s, so the read timeout never fires (target p99 <= 50 ms);
# and, for context, the saturation throughput of GET /v1/jobs/{id} with wrk (64 connections that
# send the next request as soon as an answer arrives; its p99 is the queueing of a 2-core machine
# shared by the server and the load generator, not a client's experience).
# The two servers are measured alternately, ROUNDS times; the medians are printed. Each server
# is started on a free port with a temporary data folder.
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
run_paced() {  # PORT PATH CLIENTS -> the RESULT line
  "$PY" "$ROOT/bench/paced_clients.py" "$1" "$2" "$3" 0.05 "$SECS" 2 | grep '^RESULT' | sed 's/^RESULT //'
}

start new                       # the defaults (--http-threads 128, started on demand)
start old --http-threads 8      # control: the old fixed pool size

field() { echo "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
# "p99 X ms, T timeouts, R answers" of a RESULT line ("no answer" when nothing came back)
declare -A P99 TIMEOUTS REQS
note() {  # KEY LINE
  P99[$1]+="$(field "$2" p99_ms) "; TIMEOUTS[$1]+="$(field "$2" timeouts) "; REQS[$1]+="$(field "$2" requests) "
}

for r in $(seq 1 "$ROUNDS"); do
  for name in new old; do
    port="PORT_$name"; job="JOB_$name"
    line="$(run_paced "${!port}" "/v1/jobs/${!job}" 64)"
    echo "round $r, $name, 64 paced keep-alive clients, GET /v1/jobs/{id}: $line"
    note "poll_$name" "$line"
    slow_client "${!port}" 16 $((SECS + 3)) &
    SLOW=$!
    sleep 1
    line="$(run_paced "${!port}" /healthz 8)"
    kill "$SLOW" 2>/dev/null || true; wait "$SLOW" 2>/dev/null || true
    echo "round $r, $name, /healthz (8 paced clients) with 16 half-sent requests open: $line"
    note "slow_$name" "$line"
    line="$(run_wrk 64 "http://127.0.0.1:${!port}/v1/jobs/${!job}")"
    echo "round $r, $name, wrk saturation, 64 connections, GET /v1/jobs/{id}: $line"
    note "sat_$name" "$line"
  done
done
echo
echo "medians over $ROUNDS rounds of ${SECS} s:"
for k in poll slow sat; do
  case $k in
    poll) label="64 paced keep-alive clients, GET /v1/jobs/{id}" ;;
    slow) label="/healthz while 16 half-sent requests are open" ;;
    sat) label="wrk saturation, 64 connections, GET /v1/jobs/{id}" ;;
  esac
  for name in new old; do
    p="$(echo ${P99[${k}_$name]} | tr ' ' '\n' | median)"
    t="$(echo ${TIMEOUTS[${k}_$name]} | tr ' ' '\n' | median)"
    n="$(echo ${REQS[${k}_$name]} | tr ' ' '\n' | median)"
    cfg="$([ "$name" = new ] && echo 'default (--http-threads 128)' || echo 'control (--http-threads 8)')"
    if [ "${n%.*}" = 0 ]; then echo "  $label, $cfg: no answer at all (starved), $t timeouts"
    else echo "  $label, $cfg: p99 $p ms, $t timeouts, $n answers"; fi
  done
done
