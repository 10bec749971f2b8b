#!/usr/bin/env bash
# Installs the dependencies, builds rcnav and runs the main job: the job service (REST API and
# the web page at http://127.0.0.1:8080/), keeping its jobs, datasets and models in ./rcnav-data.
# Extra arguments go to `rcnav serve` (see `build/server/rcnav serve --help`); stop it with Ctrl-C.
# The engine demo (NARMA-10 and a free-running sine generator) is `build/server/rcnav demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${RCNAV_BUILD_DIR:-build}
"$BUILD_DIR/server/rcnav" demo --reservoirs 4
echo
exec "$BUILD_DIR/server/rcnav" serve --data-dir rcnav-data "$@"
