#!/usr/bin/env bash
# Installs the dependencies, builds rcnav and runs the main job: the demo, which trains and tests
# reservoirs on a generated task and prints their metrics. Extra arguments go to `rcnav demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${RCNAV_BUILD_DIR:-build}
exec "$BUILD_DIR/server/rcnav" demo "$@"
