#!/usr/bin/env bash
# An MLflow tracking server for many writers (training jobs on cluster nodes): SQLite
# behind one server process, artifacts served by it into a folder (docs/cluster.md).
#
#   scripts/mlflow_server.sh start    # start in the background; waits until it answers
#   scripts/mlflow_server.sh status   # exit 0 iff it answers; prints its URI
#   scripts/mlflow_server.sh uri      # the URI to put in the config's mlflow.tracking_uri
#   scripts/mlflow_server.sh stop     # stops it (its process group, by the recorded PID and
#                                     # start time: never another process that got the PID)
#
# Settings (environment):
#   KROCK_MLFLOW_DIR        state folder: PID, log, database, artifacts
#                           (default <repo>/results/mlflow-server)
#   KROCK_MLFLOW_HOST       interface to bind (default 127.0.0.1; 0.0.0.0 for other nodes)
#   KROCK_MLFLOW_PORT       port (default 5050)
#   KROCK_MLFLOW_BACKEND    backend store URI (default sqlite:///<dir>/mlflow.db)
#   KROCK_MLFLOW_ARTIFACTS  artifact folder, on the shared filesystem (default <dir>/artifacts)
#   KROCK_MLFLOW_ALLOWED_HOSTS  Host headers to accept besides localhost and private IPs
#   KROCK_MLFLOW_BIN        the mlflow executable (default the project's .venv, else PATH)
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="${KROCK_MLFLOW_DIR:-$ROOT/results/mlflow-server}"
HOST="${KROCK_MLFLOW_HOST:-127.0.0.1}"
PORT="${KROCK_MLFLOW_PORT:-5050}"
mkdir -p "$DIR"
DIR="$(cd "$DIR" && pwd)"
BACKEND="${KROCK_MLFLOW_BACKEND:-sqlite:///$DIR/mlflow.db}"
ARTIFACTS="${KROCK_MLFLOW_ARTIFACTS:-$DIR/artifacts}"
if [[ -n ${KROCK_MLFLOW_BIN:-} ]]; then
    MLFLOW="$KROCK_MLFLOW_BIN"
elif [[ -x $ROOT/.venv/bin/mlflow ]]; then
    MLFLOW="$ROOT/.venv/bin/mlflow"
else
    MLFLOW="$(command -v mlflow || true)"
fi
PIDFILE="$DIR/server.pid"
# Clients on this machine reach a 0.0.0.0 server on 127.0.0.1.
CLIENT_HOST="$HOST"
[[ $HOST == 0.0.0.0 ]] && CLIENT_HOST="$(hostname -f 2>/dev/null || hostname)"

log() { printf '[mlflow-server] %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

# When a process started (clock ticks since boot on Linux, else ps's lstart): with the
# PID it identifies the process, so a PID reused by another program is not taken for it.
started() {
    local s
    if [[ -r /proc/$1/stat ]]; then
        s="$(cat "/proc/$1/stat" 2>/dev/null)" || return 0
        s="${s##*) }"  # after the command name, which may hold spaces
        # shellcheck disable=SC2086
        set -- $s
        echo "${20}"
    else
        ps -o lstart= -p "$1" 2>/dev/null | tr -s ' ' '_'
    fi
}

cmdline() {
    if [[ -r /proc/$1/cmdline ]]; then
        tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null
    else
        ps -o command= -p "$1" 2>/dev/null
    fi
}

# Running: signalled and not a zombie (an exited child its parent has not reaped yet).
alive() {
    kill -0 "$1" 2>/dev/null || return 1
    [[ ! -r /proc/$1/stat ]] || [[ "$(cut -d')' -f2 "/proc/$1/stat" 2>/dev/null)" != " Z"* ]]
}

# The server's PID, iff the PID file's process is still the one this script started: same
# PID, same start time (line 2 of the file), a command line of `mlflow server`. A process
# that merely holds the PID now is left alone (`kill -0` alone cannot tell).
pid() {
    local p t cmd
    [[ -f $PIDFILE ]] || return 0
    p="$(sed -n 1p "$PIDFILE" | tr -dc 0-9)"
    t="$(sed -n 2p "$PIDFILE")"
    [[ -n $p ]] && alive "$p" || return 0
    cmd="$(cmdline "$p")"
    if [[ -n $t && $t != "$(started "$p")" ]] || [[ $cmd != *mlflow* || $cmd != *server* ]]; then
        log "PID $p of $PIDFILE is not the server this script started (now: ${cmd:-?}); leaving it alone"
        return 0
    fi
    echo "$p"
}

healthy() {  # GET /health with bash's /dev/tcp: no curl needed
    local line
    exec 3<>"/dev/tcp/127.0.0.1/$PORT" || return 1
    printf 'GET /health HTTP/1.0\r\nHost: 127.0.0.1:%s\r\n\r\n' "$PORT" >&3
    IFS= read -r -t 5 line <&3 || true
    exec 3<&-
    [[ $line == *" 200"* ]]
}

cmd_start() {
    [[ -n $MLFLOW && -x $MLFLOW ]] || die "mlflow not found (set KROCK_MLFLOW_BIN)"
    if [[ -n "$(pid)" ]]; then
        log "already running ($(pid)): http://$CLIENT_HOST:$PORT"
        return 0
    fi
    if (exec 3<>"/dev/tcp/127.0.0.1/$PORT") 2>/dev/null; then
        die "port $PORT is taken (set KROCK_MLFLOW_PORT)"
    fi
    mkdir -p "$ARTIFACTS"
    local extra=()
    [[ -n ${KROCK_MLFLOW_ALLOWED_HOSTS:-} ]] && extra+=(--allowed-hosts "$KROCK_MLFLOW_ALLOWED_HOSTS")
    # One worker and no job runner: ~0.5 GB and ~8 s to start instead of 16 processes,
    # 3+ GB and ~25 s (platform.md). SQLite has one writer, this server process; the
    # training jobs only talk HTTP to it, artifacts included (--serve-artifacts).
    MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false MLFLOW_DISABLE_TELEMETRY=true \
        setsid "$MLFLOW" server --host "$HOST" --port "$PORT" --workers 1 \
        --backend-store-uri "$BACKEND" --serve-artifacts \
        --artifacts-destination "$ARTIFACTS" "${extra[@]}" \
        </dev/null >"$DIR/server.log" 2>&1 &
    local spid=$!
    printf '%s\n%s\n' "$spid" "$(started "$spid")" >"$PIDFILE"
    local t0=$SECONDS i
    for ((i = 0; i < 600; i++)); do
        healthy 2>/dev/null && break
        kill -0 "$spid" 2>/dev/null || die "server exited: $(tail -5 "$DIR/server.log")"
        sleep 0.2
    done
    healthy 2>/dev/null || { cmd_stop; die "no answer after 120 s (log: $DIR/server.log)"; }
    log "up in $((SECONDS - t0)) s: http://$CLIENT_HOST:$PORT (store $BACKEND, artifacts $ARTIFACTS)"
}

cmd_stop() {
    local p i
    p="$(pid)"
    if [[ -z $p ]]; then
        log "not running"
        rm -f "$PIDFILE"
        return 0
    fi
    # setsid made the server a process-group leader: its workers go with the group.
    kill -TERM -- "-$p" 2>/dev/null || kill -TERM "$p" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
        alive "$p" || break
        sleep 0.1
    done
    if alive "$p"; then
        kill -KILL -- "-$p" 2>/dev/null || kill -KILL "$p" 2>/dev/null || true
    fi
    rm -f "$PIDFILE"
    log "stopped ($p)"
}

case "${1:-}" in
    start) cmd_start ;;
    stop) cmd_stop ;;
    status)
        if [[ -n "$(pid)" ]] && healthy 2>/dev/null; then
            echo "running ($(pid)): http://$CLIENT_HOST:$PORT"
        else
            echo "not running"
            exit 1
        fi
        ;;
    uri) echo "http://$CLIENT_HOST:$PORT" ;;
    *) echo "usage: $0 start|stop|status|uri" >&2; exit 2 ;;
esac
