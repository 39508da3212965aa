# Sourced by tests/contract/run.sh and tests/schemathesis/run.sh: real wetclutch servers on free
# loopback ports, each with its own temporary SQLite database, stopped by their process ids.

SERVER_PIDS=()

# A loopback port nobody listens on now.
free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# A random bearer token.
random_token() {
    python3 -c 'import secrets; print("contract-" + secrets.token_hex(12))'
}

# start_server BIN DIR NAME PORT [serve flags…]: `BIN serve` on 127.0.0.1:PORT with the database
# DIR/NAME.db and its log in DIR/NAME.log; returns once /healthz answers, fails with the log if
# the server exits or does not answer within 30 s.
start_server() {
    local bin=$1 dir=$2 name=$3 port=$4
    shift 4
    "$bin" serve --listen "127.0.0.1:$port" --database "sqlite://$dir/$name.db" "$@" \
        >"$dir/$name.log" 2>&1 &
    local pid=$!
    SERVER_PIDS+=("$pid")
    local _
    for _ in $(seq 1 300); do
        if curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1; then
            return 0
        fi
        if ! kill -0 "$pid" 2>/dev/null; then
            break
        fi
        sleep 0.1
    done
    echo "server '$name' ($bin serve --listen 127.0.0.1:$port $*) did not come up; its log:" >&2
    cat "$dir/$name.log" >&2
    return 1
}

# Stops every server start_server started (SIGTERM: they release their jobs and exit).
stop_servers() {
    local pid
    for pid in "${SERVER_PIDS[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${SERVER_PIDS[@]}"; do
        wait "$pid" 2>/dev/null || true
    done
    SERVER_PIDS=()
}

# require_tool NAME HINT: fails loudly when NAME is not on PATH.
require_tool() {
    if ! command -v "$1" >/dev/null 2>&1; then
        echo "!!! $1 is missing: $2" >&2
        return 1
    fi
}

# The wetclutch binary to test: the first argument, else $WETCLUTCH_BIN, else the debug build.
# Fails loudly when it does not exist (this script never builds it: CI builds once).
resolve_binary() {
    local root=$1 given=${2:-${WETCLUTCH_BIN:-}}
    local bin=${given:-${CARGO_TARGET_DIR:-$root/target}/debug/wetclutch}
    if [ ! -x "$bin" ]; then
        echo "!!! no wetclutch binary at $bin: build it first (cargo build --bin wetclutch) or pass its path" >&2
        return 1
    fi
    (cd "$(dirname "$bin")" && echo "$(pwd)/$(basename "$bin")")
}

# A file's content hash, to know when a cached install is stale.
content_hash() {
    cat "$@" | sha256sum | cut -d' ' -f1
}
