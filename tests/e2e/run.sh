#!/usr/bin/env bash
# End-to-end tests of the browser workbench: real headless Chromium (Debian's `chromium`) driven
# by playwright-core from the npm registry, axe-core for accessibility, against the real
# `wetclutch serve` on a free loopback port with a temporary database and an API token.
#
#   WETCLUTCH_BIN=path/to/wetclutch tests/e2e/run.sh [test files]
#
# The binary defaults to target/debug/wetclutch; the tests to every tests/e2e/*.test.mjs.
#
# The npm packages (pinned in package-lock.json) are installed with `npm ci` under the cargo
# target directory, never in the checkout; Playwright never downloads a browser. A screenshot of
# every test goes to <target>/e2e-screenshots/. With E2E_UPDATE_DOCS=1 the sweep and
# optimisation views are also saved as docs/workbench-sweep.png and docs/workbench-optimise.png.
# Missing Chromium, Node.js or npm is an error, never a skip.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
BIN_ARG="${WETCLUTCH_BIN:-$ROOT/target/debug/wetclutch}"
fail() { echo "tests/e2e/run.sh: $*" >&2; exit 1; }

[ -x "$BIN_ARG" ] || fail "no wetclutch binary at $BIN_ARG (build it first: cargo build --bin wetclutch)"
BIN="$(cd "$(dirname "$BIN_ARG")" && pwd)/$(basename "$BIN_ARG")"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
[ -x "$CHROMIUM" ] || fail "Chromium is missing at $CHROMIUM (apt-get install chromium)"
command -v node >/dev/null || fail "Node.js is missing (apt-get install nodejs)"
command -v npm >/dev/null || fail "npm is missing (apt-get install npm)"
NODE_MAJOR="$(node -p 'process.versions.node.split(".")[0]')"
[ "$NODE_MAJOR" -ge 20 ] || fail "Node.js 20 or newer is needed, found $(node --version)"

TARGET="$(mkdir -p "${CARGO_TARGET_DIR:-$ROOT/target}" && cd "${CARGO_TARGET_DIR:-$ROOT/target}" && pwd)"
DEPS="$TARGET/e2e-node"
SHOTS="$TARGET/e2e-screenshots"
mkdir -p "$DEPS"
# Reinstall only when the lockfile changed.
if ! cmp -s "$HERE/package-lock.json" "$DEPS/package-lock.json" || [ ! -d "$DEPS/node_modules/playwright-core" ]; then
    cp "$HERE/package.json" "$HERE/package-lock.json" "$DEPS/"
    (cd "$DEPS" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
fi
rm -rf "$SHOTS"
mkdir -p "$SHOTS"

WORK="$(mktemp -d)"
SERVER_PID=""
cleanup() {
    if [ -n "$SERVER_PID" ]; then
        # A graceful stop waits for running jobs; after 5 s the server is stopped outright.
        kill "$SERVER_PID" 2>/dev/null || true
        for _ in $(seq 1 50); do kill -0 "$SERVER_PID" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$SERVER_PID" 2>/dev/null || true
        wait "$SERVER_PID" 2>/dev/null || true
    fi
    rm -rf "$WORK"
}
trap cleanup EXIT

PORT="$(node -e 'const s=require("net").createServer().listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')"
BASE="http://127.0.0.1:$PORT"
TOKEN="e2e-$(node -p 'require("crypto").randomBytes(12).toString("hex")')"
WETCLUTCH_API_TOKENS="$TOKEN" "$BIN" serve --listen "127.0.0.1:$PORT" \
    --database "sqlite://$WORK/e2e.db" --workers 2 --log warn >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 1 100); do
    if node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "$BASE/healthz"; then break; fi
    kill -0 "$SERVER_PID" 2>/dev/null || { cat "$WORK/server.log" >&2; fail "the server exited"; }
    sleep 0.1
done
node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "$BASE/healthz" \
    || { cat "$WORK/server.log" >&2; fail "the server did not become healthy in 10 s"; }

if [ "$#" -gt 0 ]; then TESTS=("$@"); else TESTS=("$HERE"/*.test.mjs); fi
START=$(date +%s)
set +e
E2E_BASE="$BASE" E2E_TOKEN="$TOKEN" E2E_CHROMIUM="$CHROMIUM" E2E_NODE_MODULES="$DEPS/node_modules" \
E2E_SCREENSHOTS="$SHOTS" E2E_DOCS="${E2E_UPDATE_DOCS:+$ROOT/docs}" \
    node --test --test-concurrency=1 --test-reporter=spec "${TESTS[@]}"
STATUS=$?
set -e
echo "e2e: $(($(date +%s) - START)) s; screenshots in $SHOTS"
if [ -n "${E2E_UPDATE_DOCS:-}" ]; then
    # The README's screenshots are kept small: 8-bit palettes (apt-get install pngquant).
    command -v pngquant >/dev/null || fail "pngquant is missing (apt-get install pngquant); docs/workbench-*.png are uncompressed"
    for png in "$ROOT"/docs/workbench-*.png; do pngquant --force --quality 70-95 --speed 1 --output "$png" "$png"; done
fi
if [ "$STATUS" -ne 0 ]; then
    echo "--- server log (last 40 lines) ---" >&2
    tail -40 "$WORK/server.log" >&2
fi
exit "$STATUS"
