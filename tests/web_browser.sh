#!/usr/bin/env bash
# Runs the web page's browser test (web/test/, node's test runner + playwright-core driving
# headless Chromium) against the built rcnav, or reports why it cannot: without node, the npm
# packages (web/node_modules) or Chromium it prints "web_browser: skipped: <why>" and exits 77,
# which CTest shows as skipped. scripts/setup.sh installs all three; scripts/test.sh (and so CI)
# sets RCNAV_REQUIRE_WEB_TEST=1, which turns a skip into a failure.
#
#   tests/web_browser.sh RCNAV_BIN [NODE]
set -uo pipefail
BIN="$1"
NODE="${2:-}"
WEB="$(cd "$(dirname "${BASH_SOURCE[0]}")/../web" && pwd)"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"

skip() {
  echo "web_browser: skipped: $1"
  if [ "${RCNAV_REQUIRE_WEB_TEST:-0}" = "1" ]; then
    echo "web_browser: RCNAV_REQUIRE_WEB_TEST=1, so a skip is a failure" >&2
    exit 1
  fi
  exit 77
}

if [ -z "$NODE" ] || [ ! -x "$NODE" ]; then NODE="$(command -v node || true)"; fi
[ -n "$NODE" ] || skip "node not found (scripts/setup.sh installs it)"
[ -d "$WEB/node_modules/playwright-core" ] || skip "web/node_modules/playwright-core not found (scripts/setup.sh installs it)"
[ -f "$WEB/node_modules/plotly.js-dist-min/plotly.min.js" ] || skip "web/node_modules/plotly.js-dist-min not found (scripts/setup.sh installs it)"
[ -x "$CHROMIUM" ] || skip "$CHROMIUM not found (scripts/setup.sh installs it)"
# playwright-core states the oldest node it runs on (engines.node, ">=N")
NEED="$("$NODE" -e 'const m = /(\d+)/.exec((require(process.argv[1]).engines || {}).node || ""); console.log(m ? m[1] : 0)' \
        "$WEB/node_modules/playwright-core/package.json")"
HAVE="$("$NODE" -p 'process.versions.node.split(".")[0]')"
[ "$HAVE" -ge "$NEED" ] || skip "node $("$NODE" --version) is older than playwright-core's node >= $NEED (install node $NEED or newer)"
RCNAV_BIN="$BIN" CHROMIUM="$CHROMIUM" exec "$NODE" --test "$WEB/test/"
