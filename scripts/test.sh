#!/usr/bin/env bash
# Installs the dependencies, builds rcnav and runs every test suite, then the checks of
# docs/testing.md: the sanitizer run (scripts/test_sanitizers.sh, build-asan) and a bounded fuzz
# run (scripts/fuzz.sh, build-fuzz; RCNAV_FUZZ_SECONDS per target, default 120), and the container
# test (tests/container.sh: the image of docker/ built with Podman and run). Each step runs even
# when an earlier one failed; the exit status is non-zero when any failed.
# RCNAV_SKIP_SANITIZERS=1 / RCNAV_SKIP_FUZZ=1 / RCNAV_SKIP_CONTAINER=1 leave those steps out (a
# quick local run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${RCNAV_BUILD_DIR:-build}
failed=()
t0=$(date +%s)
# setup.sh installed node, Chromium and the npm packages, so the browser test must run, not skip
RCNAV_REQUIRE_WEB_TEST=1 ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" || failed+=("test suite")
t1=$(date +%s)
echo "test: main suite $((t1 - t0)) s"
if [ "${RCNAV_SKIP_SANITIZERS:-0}" != 1 ]; then
  bash scripts/test_sanitizers.sh || failed+=("sanitizer run")
fi
t2=$(date +%s)
echo "test: sanitizer run $((t2 - t1)) s"
if [ "${RCNAV_SKIP_FUZZ:-0}" != 1 ]; then
  bash scripts/fuzz.sh "${RCNAV_FUZZ_SECONDS:-120}" || failed+=("fuzz run")
fi
t3=$(date +%s)
echo "test: fuzz run $((t3 - t2)) s"
if [ "${RCNAV_SKIP_CONTAINER:-0}" != 1 ]; then
  bash tests/container.sh || failed+=("container test")
fi
echo "test: container test $(( $(date +%s) - t3 )) s"
if [ ${#failed[@]} -gt 0 ]; then
  echo "test: FAILED: ${failed[*]}"
  exit 1
fi
echo "test: all passed"
