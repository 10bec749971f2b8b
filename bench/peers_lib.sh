# bench/peers_lib.sh — sourced by the side-by-side scripts (peers_e4.sh, peers_sweep.sh,
# python_peers.sh): ReservoirPy 0.4.2 unpacked from ../shared/peers, and a whole-process timer.
# The caller sets PY (Debian's python3) and PEERS (the peers folder).

# peers_unpack [DIR...]: a temporary folder TMP (removed at exit) with the peers' tarballs
# unpacked and compiled (and DIRs compiled too), D = the peers' drivers, PP = the PYTHONPATH of
# ReservoirPy 0.4.2 (the shim, then the tarballs' reservoirpy/ and joblib/)
peers_unpack() {
  TMP=$(mktemp -d)
  trap 'rm -rf "$TMP"' EXIT
  tar -xzf "$PEERS/reservoirpy-0.4.2.tar.gz" -C "$TMP"
  tar -xzf "$PEERS/joblib-1.5.3.tar.gz" -C "$TMP"
  "$PY" -m compileall -q "$TMP" "$@" >/dev/null || true
  D=$(cd "$PEERS/drivers" && pwd)
  PP="$D/compat04:$D:$TMP"
}

# peers_timed LABEL OUT command...: runs the command with its output in OUT and prints
# "LABEL seconds" (bash's microsecond clock); a failure prints OUT's tail and exits
peers_timed() {
  local label=$1 out=$2
  shift 2
  local t0=$EPOCHREALTIME
  "$@" >"$out" 2>&1 || { echo "$(basename "$0"): $label failed:" >&2; tail -5 "$out" >&2; exit 1; }
  local t1=$EPOCHREALTIME
  "$PY" -c "import sys; print(sys.argv[1], round(float(sys.argv[3]) - float(sys.argv[2]), 3))" "$label" "$t0" "$t1"
}
