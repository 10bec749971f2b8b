#!/usr/bin/env bash
# The installed CMake package end to end: installs the build into a temporary prefix
# (`cmake --install`), configures and builds tests/consumer/ (find_package(rcnav)) against it and
# runs the program, which checks its own numbers and prints "consumer: ok ...". The temporary
# folder is removed afterwards. Compiles one file (~30 s).
#
#   tests/package_consumer.sh BUILD_DIR [CMAKE_GENERATOR] [CXX_COMPILER] [COMPILER_LAUNCHER]
set -euo pipefail
BUILD="$1"
GENERATOR="${2:-Ninja}"
CXX_COMPILER="${3:-c++}"
LAUNCHER="${4:-}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WORK="$(mktemp -d /tmp/rcnav-consumer.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT

cmake --install "$BUILD" --prefix "$WORK/prefix" > "$WORK/install.log" ||
  { cat "$WORK/install.log"; echo "package_consumer: cmake --install failed" >&2; exit 1; }
for f in lib/cmake/rcnav/rcnavConfig.cmake lib/cmake/rcnav/rcnavConfigVersion.cmake bin/rcnav \
         share/rcnav/environments/e1.json share/rcnav/experiments/reproduce.json share/rcnav/web/index.html; do
  [ -e "$WORK/prefix/$f" ] || { echo "package_consumer: $f not installed" >&2; exit 1; }
done
ARGS=(-S "$HERE/consumer" -B "$WORK/build" -G "$GENERATOR" -DCMAKE_BUILD_TYPE=Release
      -DCMAKE_PREFIX_PATH="$WORK/prefix" -DCMAKE_CXX_COMPILER="$CXX_COMPILER")
if [ -n "$LAUNCHER" ]; then ARGS+=(-DCMAKE_CXX_COMPILER_LAUNCHER="$LAUNCHER"); fi
cmake "${ARGS[@]}" > "$WORK/configure.log" 2>&1 ||
  { cat "$WORK/configure.log"; echo "package_consumer: configuring the consumer failed" >&2; exit 1; }
cmake --build "$WORK/build" > "$WORK/build.log" 2>&1 ||
  { cat "$WORK/build.log"; echo "package_consumer: building the consumer failed" >&2; exit 1; }
OUT="$("$WORK/build/rcnav_consumer")" || { echo "$OUT"; echo "package_consumer: the consumer failed" >&2; exit 1; }
echo "$OUT"
grep -q '^consumer: ok' <<< "$OUT" || { echo "package_consumer: no 'consumer: ok' line" >&2; exit 1; }
# the installed program reads the installed environments (RCNAV_ENV_DIR, rcnav/core/data_dir.h)
RCNAV_ENV_DIR="$WORK/prefix/share/rcnav/environments" "$WORK/prefix/bin/rcnav" render --env e1 --out "$WORK/e1.svg"
grep -q '<svg' "$WORK/e1.svg" || { echo "package_consumer: the installed rcnav rendered no SVG" >&2; exit 1; }
mkdir "$WORK/empty"
if RCNAV_ENV_DIR="$WORK/empty" "$WORK/prefix/bin/rcnav" render --env e1 --out "$WORK/none.svg" 2> /dev/null; then
  echo "package_consumer: rcnav ignored RCNAV_ENV_DIR" >&2; exit 1
fi
echo "package_consumer: ok"
