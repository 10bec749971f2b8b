#!/usr/bin/env bash
# The hostile-client test of the job service (tests/hostile.py: invalid UTF-8, 1e400, duplicate
# keys, huge and chunked bodies, slow clients, time limits, a full disk, two instances, signals,
# kill -9). Starts its own servers on loopback port 0; bounded time (~1 min).
#
#   tests/hostile.sh [path/to/rcnav]        (default: build/server/rcnav, or $RCNAV_BIN)
set -euo pipefail
exec /usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/hostile.py" "$@"
