#!/usr/bin/env bash
# Installs the dependencies, builds rcnav and runs every test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${RCNAV_BUILD_DIR:-build}
# setup.sh installed node, Chromium and the npm packages, so the browser test must run, not skip
RCNAV_REQUIRE_WEB_TEST=1 ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
