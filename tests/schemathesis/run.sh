#!/usr/bin/env bash
# schemathesis (from PyPI) against the running server's /openapi.json: every operation, the
# stateful phase over OpenAPI links where the document defines them, at least MIN_CASES
# generated cases in all, and the checks not_a_server_error, status_code_conformance,
# content_type_conformance and response_schema_conformance. Exits non-zero on any failure.
#
# The virtualenv lives under the cargo target directory (never committed); the server runs on a
# free loopback port with a temporary database and an API token, which schemathesis sends.
# Only if PyPI cannot be reached does the script skip, loudly, with exit code 0.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."

TARGET="$(mkdir -p "${CARGO_TARGET_DIR:-target}" && cd "${CARGO_TARGET_DIR:-target}" && pwd)"
VENV="$TARGET/schemathesis-venv"
SCHEMATHESIS_VERSION="${SCHEMATHESIS_VERSION:-4.*}"
MAX_EXAMPLES="${SCHEMATHESIS_MAX_EXAMPLES:-20}"
MIN_CASES="${SCHEMATHESIS_MIN_CASES:-500}"

if ! python3 - <<'PY'
import sys, urllib.request
try:
    urllib.request.urlopen("https://pypi.org/simple/schemathesis/", timeout=15)
except Exception as e:
    print(f"pypi unreachable: {e}", file=sys.stderr)
    sys.exit(1)
PY
then
    echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
    echo "!!! SKIPPING schemathesis: PyPI is unreachable, the API was NOT fuzzed.          !!!" >&2
    echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
    exit 0
fi

if [ ! -x "$VENV/bin/schemathesis" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --upgrade pip
    "$VENV/bin/pip" install --quiet "schemathesis==$SCHEMATHESIS_VERSION"
fi
"$VENV/bin/schemathesis" --version

# The debug binary (already built by `cargo test`); SCHEMATHESIS_PROFILE=release for the release one.
if [ "${SCHEMATHESIS_PROFILE:-debug}" = release ]; then
    cargo build --quiet --release --bin wetclutch
    BIN="$TARGET/release/wetclutch"
else
    cargo build --quiet --bin wetclutch
    BIN="$TARGET/debug/wetclutch"
fi

WORK="$(mktemp -d)"
SERVER_PID=""
cleanup() {
    if [ -n "$SERVER_PID" ]; then kill "$SERVER_PID" 2>/dev/null || true; wait "$SERVER_PID" 2>/dev/null || true; fi
    rm -rf "$WORK"
}
trap cleanup EXIT

PORT="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
BASE="http://127.0.0.1:$PORT"
TOKEN="schemathesis-$(python3 -c 'import secrets; print(secrets.token_hex(8))')"
# One worker and coarse limits keep the jobs that fuzzing queues from eating the machine;
# a large queue bound so that 429 stays the exception it is in production.
WETCLUTCH_API_TOKENS="$TOKEN" "$BIN" serve --listen "127.0.0.1:$PORT" \
    --database "sqlite://$WORK/schemathesis.db" --workers 1 --max-queued 100000 \
    --evaluate-timeout-s 5 --log warn >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 1 200); do
    if curl -fsS "$BASE/healthz" >/dev/null 2>&1; then break; fi
    sleep 0.1
done
curl -fsS "$BASE/healthz" >/dev/null

set +e
# From the temporary directory, so hypothesis leaves nothing in the checkout.
(cd "$WORK" && "$VENV/bin/schemathesis" run "$BASE/openapi.json" \
    --url "$BASE" \
    --header "Authorization: Bearer $TOKEN" \
    --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance \
    --phases examples,coverage,fuzzing,stateful \
    --max-examples "$MAX_EXAMPLES" \
    --seed 1 \
    --request-timeout 30 \
    --generation-database none \
    --no-color) 2>&1 | tee "$WORK/schemathesis.out"
STATUS=${PIPESTATUS[0]}
set -e

# The summary line, e.g. "Test cases: 1234 generated, 1234 passed".
CASES="$(grep -Eo '[0-9]+ generated' "$WORK/schemathesis.out" | tail -1 | grep -Eo '[0-9]+' || echo 0)"
echo "schemathesis: $CASES generated cases (minimum $MIN_CASES), exit status $STATUS"
if [ "$STATUS" -ne 0 ]; then
    echo "--- server log (last 50 lines) ---"; tail -50 "$WORK/server.log"
    exit "$STATUS"
fi
if [ "$CASES" -lt "$MIN_CASES" ]; then
    echo "schemathesis generated only $CASES cases; at least $MIN_CASES are required" >&2
    exit 1
fi
