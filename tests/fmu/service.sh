#!/usr/bin/env bash
# tests/fmu/service.sh [BIN]
#
# The drag FMU as the service hands it out, held to its map by FMPy: starts BIN (default
# target/debug/wetclutch) on a fresh SQLite file, submits two small maps over real HTTP (one
# without a flow axis, one with), downloads each GET /v1/maps/{id} body and its drag.fmu, and
# gives the pairs to run.sh (FMPy validation and simulation against an interpolation written in
# check_fmu.py). Then run.sh's own synthetic maps, packaged without the service.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
HERE="$ROOT/tests/fmu"
# shellcheck source=tests/contract/lib/servers.sh
source "$ROOT/tests/contract/lib/servers.sh"
BIN="$(resolve_binary "$ROOT" "${1:-}")"
require_tool curl "apt-get install curl"

WORK="$(mktemp -d)"
trap 'stop_servers; rm -rf "$WORK"' EXIT
PORT="$(free_port)"
start_server "$BIN" "$WORK" fmu "$PORT" --workers 1 --log warn
BASE="http://127.0.0.1:$PORT"

# map NAME BODY: submits a map, waits for it, writes NAME.json and NAME.fmu into $WORK.
map() {
    local name=$1 body=$2 job state
    job="$(curl -fsS -X POST "$BASE/v1/maps" -H 'Content-Type: application/json' -d "$body" |
        python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')"
    for _ in $(seq 1 600); do
        state="$(curl -fsS "$BASE/v1/jobs/$job" | python3 -c 'import json, sys; print(json.load(sys.stdin)["state"])')"
        case "$state" in
        succeeded) break ;;
        failed | cancelled)
            echo "map $name ended $state" >&2
            curl -sS "$BASE/v1/jobs/$job" >&2
            return 1
            ;;
        esac
        sleep 0.2
    done
    [ "$state" = succeeded ] || { echo "map $name did not finish: $state" >&2; return 1; }
    curl -fsS "$BASE/v1/maps/$job" -o "$WORK/$name.json"
    curl -fsS "$BASE/v1/maps/$job/drag.fmu" -o "$WORK/$name.fmu"
    echo "$WORK/$name.fmu $WORK/$name.json"
}

# Coarse speeds that cross the reference plate's rubbing onset, so in_contact changes on the grid.
SPEEDS='"from_rpm": 500, "to_rpm": 6500, "step_rpm": 1000'
PAIRS=()
read -r -a P <<<"$(map temperatures "{\"preset\": \"radial\", $SPEEDS, \"oil_temperatures_c\": [30, 50, 70]}")"
PAIRS+=("${P[@]}")
read -r -a P <<<"$(map flows "{\"preset\": \"radial\", $SPEEDS, \"oil_temperatures_c\": [40, 60], \"supply_flows_l_min\": [1.0, 2.5]}")"
PAIRS+=("${P[@]}")
stop_servers

"$HERE/run.sh" "${PAIRS[@]}"
"$HERE/run.sh"
