#!/usr/bin/env bash
# Fuzzes the request-body and config readers (tests/fuzz/) for a bounded time, with libFuzzer,
# AddressSanitizer and UndefinedBehaviorSanitizer (Debian's clang), and fails on any finding.
#
#   scripts/fuzz.sh [SECONDS]     seconds per target (default 60); targets run one after the other
#
# Configures build-fuzz (clang, RelWithDebInfo, -DRCNAV_FUZZ=ON, RCNAV_SANITIZE=address;undefined;
# $RCNAV_FUZZ_BUILD_DIR to change it), builds only the fuzz targets (and the libraries they
# link), and runs each on a copy of its seed corpus (tests/fuzz/corpus/<target>/, so the inputs
# the run adds do not touch the tree) with the dictionary tests/fuzz/json.dict (table.dict for
# fuzz_table) and
#   -max_len=4096 -rss_limit_mb=2048 -timeout=10
# (a size that is valid but allocates more than 2 GiB at parse time is a finding). A crash,
# leak, timeout or out-of-memory leaves a reproducer in build-fuzz/fuzz-run/<target>/ whose path
# is printed; replay one with  build-fuzz/tests/fuzz/<target> <file>  and, once fixed, copy it
# into tests/fuzz/corpus/<target>/ as finding-<what>.json (ctest fuzz_corpus_replay replays it).
set -euo pipefail
cd "$(dirname "$0")/.."
SECS="${1:-60}"
BUILD_DIR="${RCNAV_FUZZ_BUILD_DIR:-build-fuzz}"
TARGETS=(fuzz_job_request fuzz_configs fuzz_table)

command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (scripts/setup.sh installs clang)" >&2; exit 2; }
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  LAUNCHER=()
  if command -v ccache >/dev/null; then
    LAUNCHER=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  fi
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ "${LAUNCHER[@]}" \
    -DRCNAV_FUZZ=ON -DRCNAV_SANITIZE="address;undefined" -DRCNAV_BUILD_TESTS=OFF -DRCNAV_BUILD_BENCH=OFF
fi
start=$(date +%s)
cmake --build "$BUILD_DIR" -j "${RCNAV_JOBS:-2}" --target "${TARGETS[@]}"
echo "fuzz: build $(( $(date +%s) - start )) s"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
RUN="$BUILD_DIR/fuzz-run"
rm -rf "$RUN"
failed=0
for t in "${TARGETS[@]}"; do
  mkdir -p "$RUN/$t/corpus"
  cp tests/fuzz/corpus/"$t"/* "$RUN/$t/corpus/"
  echo "fuzz: $t for $SECS s"
  set +e
  dict=tests/fuzz/json.dict
  [ "$t" = fuzz_table ] && dict=tests/fuzz/table.dict  # file formats, not JSON
  "$BUILD_DIR/tests/fuzz/$t" -max_total_time="$SECS" -max_len=4096 -rss_limit_mb=2048 -timeout=10 \
    -dict="$dict" -artifact_prefix="$RUN/$t/" -print_final_stats=1 \
    "$RUN/$t/corpus" > "$RUN/$t/log" 2>&1
  rc=$?
  set -e
  grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ *DONE)' "$RUN/$t/log" | sed "s/^/fuzz: $t: /" || true
  repro=$(ls "$RUN/$t"/crash-* "$RUN/$t"/leak-* "$RUN/$t"/timeout-* "$RUN/$t"/oom-* 2>/dev/null || true)
  if [ "$rc" -ne 0 ] || [ -n "$repro" ]; then
    failed=1
    echo "fuzz: $t FAILED (exit $rc); the end of $RUN/$t/log:"
    grep -v '^#[0-9]' "$RUN/$t/log" | tail -n 40
    for f in $repro; do echo "fuzz: reproducer: $f"; done
  else
    echo "fuzz: $t: no finding ($(ls "$RUN/$t/corpus" | wc -l) inputs in the corpus now)"
  fi
done
echo "fuzz: total $(( $(date +%s) - start )) s"
exit "$failed"
