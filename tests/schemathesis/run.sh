#!/usr/bin/env bash
# tests/schemathesis/run.sh [path-to-wetclutch-binary]
#
# schemathesis (pinned in requirements.txt) against the real server's /openapi.json: every check
# (`--checks all`), every phase (examples, coverage, fuzzing, stateful), in two passes:
#
#   open   a loopback server without tokens (its document must not demand bearer auth)
#   token  a server with an API token, which schemathesis sends (and leaves out for ignored_auth)
#   read   a server whose only token has the `read` scope (every POST and DELETE 403, never 5xx)
#
# each with at least MIN_CASES generated cases and no failure. The exceptions a check cannot
# know are in schemathesis.toml and hooks.py (see there). Exits non-zero on any failure.
#
# The binary defaults to $WETCLUTCH_BIN, else target/debug/wetclutch; nothing is built here.
# The virtualenv lives under the cargo target directory and is reused while the pins hold.
#
# Knobs: SCHEMATHESIS_MAX_EXAMPLES (per operation and phase, default 12: over 3 000 cases a pass
# in about 2 minutes; 40 takes 15), SCHEMATHESIS_MIN_CASES
# (per pass, default 1000; the read pass creates nothing, so its stateful phase has no links to
# follow: SCHEMATHESIS_MIN_CASES_READ, default 300), SCHEMATHESIS_PASSES (default
# "open token read"), SCHEMATHESIS_SEED.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
HERE="$ROOT/tests/schemathesis"
# shellcheck source=tests/contract/lib/servers.sh
source "$ROOT/tests/contract/lib/servers.sh"

require_tool python3 "apt-get install python3 python3-venv"
require_tool curl "apt-get install curl"
BIN="$(resolve_binary "$ROOT" "${1:-}")"

TARGET="$(mkdir -p "${CARGO_TARGET_DIR:-$ROOT/target}" && cd "${CARGO_TARGET_DIR:-$ROOT/target}" && pwd)"
VENV="$TARGET/schemathesis-venv"
MAX_EXAMPLES="${SCHEMATHESIS_MAX_EXAMPLES:-12}"
MIN_CASES="${SCHEMATHESIS_MIN_CASES:-1000}"
MIN_CASES_READ="${SCHEMATHESIS_MIN_CASES_READ:-300}"
PASSES="${SCHEMATHESIS_PASSES:-open token read}"
SEED="${SCHEMATHESIS_SEED:-1}"

STAMP="$(content_hash "$HERE/requirements.txt")"
if [ "$(cat "$VENV/.installed" 2>/dev/null)" != "$STAMP" ]; then
    rm -rf "$VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --disable-pip-version-check --no-deps -r "$HERE/requirements.txt"
    "$VENV/bin/pip" check
    echo "$STAMP" >"$VENV/.installed"
fi
"$VENV/bin/schemathesis" --version

WORK="$(mktemp -d)"
cleanup() {
    stop_servers
    rm -rf "$WORK"
}
trap cleanup EXIT

echo "== the exceptions' own rules (rules.py) against closed forms, and the rules the document states"
"$BIN" openapi >"$WORK/openapi.json"
(cd "$HERE" && PYTHONDONTWRITEBYTECODE=1 WETCLUTCH_OPENAPI="$WORK/openapi.json" \
    "$VENV/bin/python" -m pytest -p no:cacheprovider -q test_rules.py test_document.py)

# run_pass NAME [serve flags…] → 0 when the pass had no failure and enough cases.
run_pass() {
    local name=$1
    shift
    local port token auth=() token_flags=()
    port="$(free_port)"
    if [ "$name" = token ]; then
        token="$(random_token)"
        auth=(--header "Authorization: Bearer $token")
        token_flags=(--api-token "$token")
    fi
    if [ "$name" = read ]; then
        token="$(random_token)"
        printf 'schemathesis-reader read %s\n' "$(printf '%s' "$token" | sha256sum | cut -d' ' -f1)" \
            >"$WORK/read-tokens"
        auth=(--header "Authorization: Bearer $token")
        token_flags=(--api-tokens-file "$WORK/read-tokens")
    fi
    # One worker and a large queue bound: the jobs fuzzing queues must not eat the machine, and
    # 429 stays the exception it is in production.
    start_server "$BIN" "$WORK" "$name" "$port" "${token_flags[@]}" \
        --workers 1 --max-queued 100000 --evaluate-timeout-s 5 --log warn
    local base="http://127.0.0.1:$port" start=$SECONDS status
    mkdir -p "$WORK/$name"
    set +e
    # From the temporary directory, so that hypothesis leaves nothing in the checkout.
    (cd "$WORK/$name" && WETCLUTCH_PASS="$name" PYTHONPATH="$HERE" SCHEMATHESIS_HOOKS="$HERE/hooks.py" \
        "$VENV/bin/schemathesis" --config-file "$HERE/schemathesis.toml" --no-color \
        run "$base/openapi.json" --url "$base" "${auth[@]}" \
        --checks all \
        --phases examples,coverage,fuzzing,stateful \
        --max-examples "$MAX_EXAMPLES" \
        --seed "$SEED" \
        --request-timeout 30 \
        --generation-database none \
        --continue-on-failure \
        --report json --report-json-path "$WORK/$name/report.json") 2>&1 | tee "$WORK/$name/output.txt"
    status=${PIPESTATUS[0]}
    set -e
    if [ "$name" = read ]; then
        # Independently of schemathesis: a read token cannot submit, and is told why.
        local refused
        refused="$(curl -s -o "$WORK/read/refused.json" -w '%{http_code}' "${auth[@]}" \
            -H 'content-type: application/json' -d '{"speeds_rpm": [1000]}' "$base/v1/sweeps")"
        if [ "$refused" != 403 ] || ! grep -q 'lacks the `submit` scope' "$WORK/read/refused.json"; then
            echo "the read token's POST /v1/sweeps was answered $refused: $(cat "$WORK/read/refused.json")" >&2
            status=1
        fi
    fi
    stop_servers
    local cases minimum=$MIN_CASES
    [ "$name" = read ] && minimum=$MIN_CASES_READ
    cases="$(grep -Eo '[0-9]+ generated' "$WORK/$name/output.txt" | tail -1 | grep -Eo '[0-9]+' || echo 0)"
    echo "schemathesis pass '$name': $cases generated cases (minimum $minimum), exit status $status, $((SECONDS - start)) s"
    if [ "$status" -ne 0 ]; then
        echo "--- server log of pass '$name' (last 30 lines) ---"
        tail -30 "$WORK/$name.log"
        return 1
    fi
    if [ "$cases" -lt "$minimum" ]; then
        echo "schemathesis pass '$name' generated only $cases cases; at least $minimum are required" >&2
        return 1
    fi
}

PASSED=()
FAILED=()
for pass in $PASSES; do
    echo "== schemathesis pass '$pass'"
    if run_pass "$pass"; then PASSED+=("$pass"); else FAILED+=("$pass"); fi
done
echo "schemathesis: ${#PASSED[@]} passed, ${#FAILED[@]} failed"
[ "${#FAILED[@]}" -eq 0 ]
