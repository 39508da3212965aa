#!/usr/bin/env bash
# tests/contract/run.sh [path-to-wetclutch-binary]
#
# The service held to its OpenAPI document by tools nobody here wrote, each against a real
# server this script starts on a free loopback port with a temporary database:
#
#   python-generate  openapi-python-client (pinned) generates a client from /openapi.json of a
#                    server with a token; any warning not in python/generator-warnings.allow fails
#   python-types     mypy --strict, no Any, no cast: the driver uses the typed models only (the
#                    event stream's JSON is read into them in python/follow_events.py)
#   python-run       the driver (pytest): design, sweep, curve, optimisation, a stage's front,
#                    partial designs over a stored calibrated design and a saved front design
#                    (the stored values survive), a job's events followed to its final state
#   ts-generate      openapi-typescript (pinned) types from /openapi.json of a server without tokens
#   ts-types         tsc --strict (TypeScript 5, pinned) on the driver and a partial design; no casts,
#                    non-null assertions or `any` (src/escapes.ts reads the syntax tree)
#   ts-run           the compiled driver through openapi-fetch (pinned), on node's test runner: the
#                    same checks as python-run, events streamed with `parseAs: "stream"`
#   browser          Debian's Chromium through playwright-core (pinned): /docs offline, an
#                    EventSource on a finished job, a cross-origin fetch with the documented headers
#
# Every step runs even when an earlier one failed, so one run lists every failure; the script
# exits non-zero if any step failed. The binary defaults to $WETCLUTCH_BIN, else
# target/debug/wetclutch; nothing is built here. Installs (a virtualenv, `npm ci`) and generated
# clients live under the cargo target directory and are reused while their pins are unchanged.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
HERE="$ROOT/tests/contract"
# shellcheck source=tests/contract/lib/servers.sh
source "$HERE/lib/servers.sh"

CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
MISSING=0
require_tool python3 "apt-get install python3 python3-venv" || MISSING=1
require_tool node "apt-get install nodejs (version 20 or newer)" || MISSING=1
require_tool npm "apt-get install npm" || MISSING=1
require_tool curl "apt-get install curl" || MISSING=1
if [ ! -x "$CHROMIUM" ]; then
    echo "!!! Chromium is missing at $CHROMIUM: apt-get install chromium (or set CHROMIUM)" >&2
    MISSING=1
fi
if [ "$MISSING" -ne 0 ]; then
    echo "!!! tests/contract cannot run: the tools above are missing" >&2
    exit 1
fi
if ! node -e 'process.exit(Number(process.versions.node.split(".")[0]) >= 20 ? 0 : 1)'; then
    echo "!!! node $(node --version) is too old: tests/contract needs node 20 or newer" >&2
    exit 1
fi
BIN="$(resolve_binary "$ROOT" "${1:-}")"

TARGET="$(mkdir -p "${CARGO_TARGET_DIR:-$ROOT/target}" && cd "${CARGO_TARGET_DIR:-$ROOT/target}" && pwd)"
CACHE="$TARGET/contract"
VENV="$CACHE/python-venv"
NODE_DIR="$CACHE/node"
mkdir -p "$CACHE"

WORK="$(mktemp -d)"
cleanup() {
    stop_servers
    rm -rf "$WORK"
}
trap cleanup EXIT

timed() {
    local start=$SECONDS
    "$@"
    local status=$?
    echo "    ($((SECONDS - start)) s)"
    return $status
}

echo "== installing (cached under $CACHE)"
PY_STAMP="$(content_hash "$HERE/python/requirements.txt")"
if [ "$(cat "$VENV/.installed" 2>/dev/null)" != "$PY_STAMP" ]; then
    rm -rf "$VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --disable-pip-version-check --no-deps \
        -r "$HERE/python/requirements.txt"
    "$VENV/bin/pip" check
    echo "$PY_STAMP" >"$VENV/.installed"
fi
NODE_STAMP="$(content_hash "$HERE/node/package.json" "$HERE/node/package-lock.json")"
if [ "$(cat "$NODE_DIR/.installed" 2>/dev/null)" != "$NODE_STAMP" ]; then
    rm -rf "$NODE_DIR"
    mkdir -p "$NODE_DIR"
    cp "$HERE/node/package.json" "$HERE/node/package-lock.json" "$NODE_DIR/"
    # playwright-core never downloads browsers, and no package here needs an install script.
    (cd "$NODE_DIR" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --ignore-scripts --no-audit --no-fund --loglevel=error)
    echo "$NODE_STAMP" >"$NODE_DIR/.installed"
fi
# The TypeScript sources are copied next to their node_modules, so that tsc resolves the pinned
# packages; the generated types are written beside them, and tsc compiles all to dist/.
rm -rf "$NODE_DIR/src"
cp -r "$HERE/node/src" "$HERE/node/tsconfig.json" "$NODE_DIR/"
mkdir -p "$NODE_DIR/src/generated"

echo "== starting servers ($BIN)"
TOKEN="$(random_token)"
TOKEN_PORT="$(free_port)"
OPEN_PORT="$(free_port)"
PAGE_PORT="$(free_port)"
DEAD_PORT="$(free_port)"
TOKEN_BASE="http://127.0.0.1:$TOKEN_PORT"
OPEN_BASE="http://127.0.0.1:$OPEN_PORT"
# One worker each: the jobs here are small, and the machine is shared.
start_server "$BIN" "$WORK" token "$TOKEN_PORT" --api-token "$TOKEN" --workers 1 --log warn
start_server "$BIN" "$WORK" open "$OPEN_PORT" --workers 1 --log warn \
    --cors-origins "http://127.0.0.1:$PAGE_PORT"
echo "    with a token: $TOKEN_BASE; without: $OPEN_BASE (CORS for http://127.0.0.1:$PAGE_PORT)"

PASSED=()
FAILED=()
step() {
    local name=$1
    shift
    echo "== $name"
    if timed "$@"; then
        PASSED+=("$name")
    else
        FAILED+=("$name")
        echo "!!! $name FAILED"
    fi
}

PY_CLIENT="$CACHE/python-client"
python_generate() {
    rm -rf "$PY_CLIENT"
    mkdir -p "$PY_CLIENT"
    # The generator's post-hooks (ruff) come from the virtualenv.
    PATH="$VENV/bin:$PATH" "$VENV/bin/python" "$HERE/python/generate_client.py" \
        "$TOKEN_BASE/openapi.json" "$PY_CLIENT/wetclutch_client"
}

# A cast or a silenced checker would let an untyped value through; neither may appear outside
# comments.
no_escape_hatches() {
    local pattern=$1
    shift
    if grep -nHE "$pattern" "$@" | grep -vE '^[^:]+:[0-9]+:\s*(//|#|\*)'; then
        echo "the lines above escape the type checker (forbidden in the contract drivers)" >&2
        return 1
    fi
}

python_types() {
    no_escape_hatches '(\bcast\(|type: *ignore|typing import.*\bAny\b|to_dict\(|from_dict\(|additional_properties)' \
        "$HERE/python/test_generated_client.py" || return 1
    (cd "$HERE/python" && MYPYPATH="$PY_CLIENT" "$VENV/bin/mypy" --config-file mypy.ini \
        --cache-dir "$CACHE/mypy-cache" test_generated_client.py)
}

python_run() {
    (cd "$WORK" && PYTHONPATH="$PY_CLIENT" PYTHONDONTWRITEBYTECODE=1 \
        WETCLUTCH_BASE_URL="$TOKEN_BASE" WETCLUTCH_TOKEN="$TOKEN" \
        "$VENV/bin/pytest" -p no:cacheprovider --rootdir "$HERE/python" -q -rA \
        "$HERE/python/test_generated_client.py")
}

ts_generate() {
    rm -f "$NODE_DIR/src/generated/wetclutch.ts"
    (cd "$NODE_DIR" && node_modules/.bin/openapi-typescript "$OPEN_BASE/openapi.json" --default-non-nullable false \
        -o src/generated/wetclutch.ts)
}

ts_types() {
    local status=0
    (cd "$NODE_DIR" && rm -rf dist && node_modules/.bin/tsc --version && node_modules/.bin/tsc -p tsconfig.json) || status=1
    # No casts, non-null assertions, `any` or silenced errors in the drivers (the checker's
    # own test first).
    (cd "$NODE_DIR" && node --test --test-reporter=dot dist/escapes.test.js &&
        node dist/no-casts.js src/contract.ts src/events.ts src/partial-design.ts \
            src/driver.test.ts src/browser.test.ts) || status=1
    return $status
}

node_tests() {
    (cd "$NODE_DIR" && WETCLUTCH_BASE_URL="$OPEN_BASE" CONTRACT_PAGE_PORT="$PAGE_PORT" CONTRACT_DEAD_PORT="$DEAD_PORT" \
        CHROMIUM="$CHROMIUM" PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 \
        node --test --test-reporter=spec "$@")
}

step python-generate python_generate
step python-types python_types
step python-run python_run
step ts-generate ts_generate
step ts-types ts_types
step ts-run node_tests dist/driver.test.js
step browser node_tests dist/browser.test.js

stop_servers
for name in "${FAILED[@]}"; do
    echo "--- server logs after a failure (last 20 lines each) ---"
    for log in "$WORK"/*.log; do
        echo "# $(basename "$log")"
        tail -20 "$log"
    done
    break
done
echo "contract steps passed: ${PASSED[*]:-none}"
echo "contract steps failed: ${FAILED[*]:-none}"
echo "contract: ${#PASSED[@]} passed, ${#FAILED[@]} failed"
[ "${#FAILED[@]}" -eq 0 ]
