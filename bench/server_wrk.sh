#!/usr/bin/env bash
# Load figures of the job service with wrk (loopback): the status route of one finished job, and
# a burst of job submissions against a small queue (202 until full, then 429). Starts its own
# server on a free port with a temporary data folder and stops it at the end.
#
#   bench/server_wrk.sh [path/to/rcnav] [seconds=10] [connections=8]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="${1:-$ROOT/build/server/rcnav}"
SECS="${2:-10}"
CONN="${3:-8}"
WORK="$(mktemp -d /tmp/rcnav-wrk.XXXXXX)"
PID=""
cleanup() {
  if [ -n "$PID" ]; then kill -TERM "$PID" 2>/dev/null || true; wait "$PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT INT TERM

"$BIN" serve --port 0 --data-dir "$WORK/data" --quiet --workers 1 --job-threads 1 --http-threads "$CONN" \
  --queue 16 > "$WORK/out" 2> "$WORK/log" &
PID=$!
for _ in $(seq 1 100); do PORT="$(sed -n 's/^port \([0-9]*\)$/\1/p' "$WORK/out")"; [ -n "$PORT" ] && break; sleep 0.1; done
BASE="http://127.0.0.1:$PORT"

ID="$(curl -s -X POST -H 'Content-Type: application/json' -d '{"kind": "simulate", "environment": "e1", "steps": 1000}' \
  "$BASE/v1/jobs" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
for _ in $(seq 1 100); do
  curl -s "$BASE/v1/jobs/$ID" | grep -q '"state":"succeeded"' && break
  sleep 0.1
done

echo "== GET /v1/jobs/{id} (status of a finished job), $CONN connections, ${SECS}s"
wrk -t 2 -c "$CONN" -d "${SECS}s" --latency "$BASE/v1/jobs/$ID"
echo
echo "== GET /healthz"
wrk -t 2 -c "$CONN" -d "${SECS}s" "$BASE/healthz"
echo
echo "== POST /v1/jobs burst (queue 16, 1 worker)"
wrk -t 2 -c "$CONN" -d "${SECS}s" -s "$ROOT/bench/server_submit.lua" "$BASE/v1/jobs"
curl -s "$BASE/metrics" | grep -E '^rcnav_(jobs|queue_length)'
