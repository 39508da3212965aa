#!/usr/bin/env bash
# tests/fmu/run.sh [FMU MAP_JSON]…
#
# The drag FMU held to its map by FMPy (pinned in requirements.txt): check_fmu.py validates each
# FMU (fmpy.validate_fmu) and simulates it with an input table against the map's values and an
# interpolation computed independently in the script (MODEL.md §11).
#
# Without arguments, it checks the synthetic maps that `cargo run --example synthetic_drag_map`
# writes with their FMUs (one without a flow axis, one with), packaged by the service's own
# `report::fmu::drag_fmu`; with arguments, each FMU against its GET /v1/maps/{id} body.
#
# The virtualenv lives under the cargo target directory and is reused while the pins hold.
# Exits non-zero on any failure.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
HERE="$ROOT/tests/fmu"
# shellcheck source=tests/contract/lib/servers.sh
source "$ROOT/tests/contract/lib/servers.sh"

require_tool python3 "apt-get install python3 python3-venv"
require_tool cargo "a Rust toolchain (README: On a fresh machine)"

TARGET="$(mkdir -p "${CARGO_TARGET_DIR:-$ROOT/target}" && cd "${CARGO_TARGET_DIR:-$ROOT/target}" && pwd)"
VENV="$TARGET/fmpy-venv"
STAMP="$(content_hash "$HERE/requirements.txt")"
if [ "$(cat "$VENV/.installed" 2>/dev/null)" != "$STAMP" ]; then
    rm -rf "$VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --disable-pip-version-check --no-deps -r "$HERE/requirements.txt"
    "$VENV/bin/pip" check
    echo "$STAMP" >"$VENV/.installed"
fi
"$VENV/bin/python" -c 'import fmpy; print("FMPy", fmpy.__version__)'

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

PAIRS=("$@")
if [ "${#PAIRS[@]}" -eq 0 ]; then
    (cd "$ROOT" && cargo run --quiet --example synthetic_drag_map -- "$WORK") >"$WORK/written"
    read -r -a PAIRS <<<"$(tr '\n' ' ' <"$WORK/written")"
fi
if [ $(("${#PAIRS[@]}" % 2)) -ne 0 ]; then
    echo "usage: tests/fmu/run.sh [FMU MAP_JSON]…" >&2
    exit 2
fi

PASSED=0
FAILED=0
for ((i = 0; i < ${#PAIRS[@]}; i += 2)); do
    if (cd "$WORK" && PYTHONDONTWRITEBYTECODE=1 "$VENV/bin/python" "$HERE/check_fmu.py" "${PAIRS[i]}" "${PAIRS[i + 1]}"); then
        PASSED=$((PASSED + 1))
    else
        FAILED=$((FAILED + 1))
    fi
done
echo "fmu: $PASSED passed, $FAILED failed"
[ "$FAILED" -eq 0 ]
