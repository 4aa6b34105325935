#!/usr/bin/env bash
# A real single-node SLURM cluster on 127.0.0.1 from Debian's packages, for tests and for
# trying the workflow's SLURM profile on one machine (docs/cluster.md).
#
#   scripts/slurm/cluster.sh install   # apt-get the packages (root, Debian/Ubuntu)
#   scripts/slurm/cluster.sh start     # munge, MariaDB, slurmdbd, slurmctld, slurmd; waits
#   scripts/slurm/cluster.sh status    # which daemons run; exit 0 iff the cluster takes jobs
#   scripts/slurm/cluster.sh stop      # stops what start started, by PID
#
# No systemd here (and policy-rc.d denies service starts): every daemon is started directly
# and its PID kept under the state folder. `start` builds a fresh cluster each time.
# Settings (environment):
#   KROCK_SLURM_DIR        state folder (default /tmp/krocktrav-slurm)
#   KROCK_SLURM_DB_PORT    MariaDB port (default 13306: 3306 is often taken on CI images)
#   KROCK_SLURM_DBD_PORT, KROCK_SLURM_CTLD_PORT, KROCK_SLURM_D_PORT (6819, 6817, 6818)
#   KROCK_SLURM_PARTITION  partition name (default debug), KROCK_SLURM_ACCOUNT (default krock)
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
DIR="${KROCK_SLURM_DIR:-/tmp/krocktrav-slurm}"
DB_PORT="${KROCK_SLURM_DB_PORT:-13306}"
DBD_PORT="${KROCK_SLURM_DBD_PORT:-6819}"
CTLD_PORT="${KROCK_SLURM_CTLD_PORT:-6817}"
D_PORT="${KROCK_SLURM_D_PORT:-6818}"
PARTITION="${KROCK_SLURM_PARTITION:-debug}"
ACCOUNT="${KROCK_SLURM_ACCOUNT:-krock}"
CLUSTER=localcluster
# The compiled-in path: the jobstep plugin strips SLURM_CONF inside jobs, so a symlink there
# is what makes srun inside a job find the config.
ETC=/etc/slurm
DAEMONS=(slurmd slurmctld slurmdbd mariadb munged)  # stop order

log() { printf '[cluster] %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

pid_of() {  # the live PID recorded for daemon $1, or nothing
    local f="$DIR/run/$1.pid" p
    [[ -f $f ]] || return 0
    p="$(tr -dc 0-9 <"$f")"
    [[ -n $p ]] && kill -0 "$p" 2>/dev/null && echo "$p"
    return 0
}

wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...: poll until COMMAND succeeds
    local secs=$1 what=$2 i
    shift 2
    for ((i = 0; i < secs * 5; i++)); do
        "$@" >/dev/null 2>&1 && return 0
        sleep 0.2
    done
    die "$what not ready after ${secs}s (logs in $DIR/log/)"
}

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

cmd_install() {
    [[ $EUID -eq 0 ]] || die "install needs root"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q --no-install-recommends slurm-wlm munge slurmdbd mariadb-server
}

render() {  # render TEMPLATE OUT: fill the @NAME@ placeholders
    sed -e "s|@DIR@|$DIR|g" -e "s|@HOST@|$HOST|g" -e "s|@CLUSTER@|$CLUSTER|g" \
        -e "s|@CPUS@|$CPUS|g" -e "s|@SOCKETS@|$SOCKETS|g" -e "s|@CORES@|$CORES|g" \
        -e "s|@THREADS@|$THREADS|g" -e "s|@MEM_MB@|$MEM_MB|g" \
        -e "s|@PARTITION@|$PARTITION|g" -e "s|@DB_PORT@|$DB_PORT|g" \
        -e "s|@DBD_PORT@|$DBD_PORT|g" -e "s|@CTLD_PORT@|$CTLD_PORT|g" \
        -e "s|@D_PORT@|$D_PORT|g" -e "s|@DB_PASS@|$DB_PASS|g" "$1" >"$2"
}

link_etc() {  # /etc/slurm/<name> -> our rendered file; never replace someone else's file
    local name=$1 target="$ETC/$1"
    if [[ -e $target || -L $target ]] && [[ "$(readlink "$target" || true)" != "$DIR/etc/$name" ]]; then
        if [[ -L $target && ! -e $target ]]; then
            rm -f "$target"  # a dangling link left by an earlier cluster
        else
            die "$target exists and is not this cluster's; refusing to replace it"
        fi
    fi
    ln -sfn "$DIR/etc/$name" "$target"
}

cmd_start() {
    [[ $EUID -eq 0 ]] || die "start needs root (daemons as root, $ETC links)"
    for b in munged mariadbd mariadb-install-db slurmdbd slurmctld slurmd sacctmgr sbatch; do
        command -v "$b" >/dev/null || [[ -x /usr/sbin/$b ]] \
            || die "$b not found: run '$0 install' first"
    done
    export PATH="$PATH:/usr/sbin"
    if cmd_status >/dev/null 2>&1; then
        log "already running (state in $DIR)"
        return 0
    fi
    cmd_stop >/dev/null 2>&1 || true
    for p in "$DB_PORT" "$DBD_PORT" "$CTLD_PORT" "$D_PORT"; do
        port_free "$p" || die "port $p is taken (set KROCK_SLURM_*_PORT, see $0)"
    done
    local t0=$SECONDS
    rm -rf "$DIR"
    mkdir -p "$DIR"/{etc,run,log,state/ctld,state/d,mysql}
    chmod 700 "$DIR"

    # The node as slurmd sees it; RealMemory above what slurmd detects drains the node.
    local conf
    conf="$(slurmd -C | head -1)"
    HOST="$(sed -n 's/.*NodeName=\([^ ]*\).*/\1/p' <<<"$conf")"
    CPUS="$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$conf")"
    SOCKETS="$(sed -n 's/.*SocketsPerBoard=\([0-9]*\).*/\1/p' <<<"$conf")"
    CORES="$(sed -n 's/.*CoresPerSocket=\([0-9]*\).*/\1/p' <<<"$conf")"
    THREADS="$(sed -n 's/.*ThreadsPerCore=\([0-9]*\).*/\1/p' <<<"$conf")"
    MEM_MB="$(($(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$conf") * 9 / 10))"
    DB_PASS="$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')"
    render "$HERE/slurm.conf.in" "$DIR/etc/slurm.conf"
    render "$HERE/slurmdbd.conf.in" "$DIR/etc/slurmdbd.conf"
    chmod 600 "$DIR/etc/slurmdbd.conf"  # slurmdbd refuses a config others can read
    # Slurm 23.11 renamed CryptoType to CredType (not tested here: Debian 12 ships 22.05).
    local major
    major="$(slurmctld -V | sed -n 's/^slurm[^0-9]*\([0-9]*\)\.\([0-9]*\).*/\1\2/p')"
    if [[ -n $major && $major -ge 2311 ]]; then
        sed -i 's|^CryptoType=crypto/munge|CredType=cred/munge|' "$DIR/etc/slurm.conf"
    fi
    mkdir -p "$ETC"
    link_etc slurm.conf
    link_etc slurmdbd.conf

    # munge: reuse one that already answers (the host's), else start our own.
    if ! (munge -n | unmunge) >/dev/null 2>&1; then
        [[ -s /etc/munge/munge.key ]] || runuser -u munge -- mungekey --create
        install -d -o munge -g munge -m 755 /run/munge
        runuser -u munge -- munged
        wait_for 10 munged bash -c 'munge -n | unmunge'
        # munged cannot write into our root-only folder: keep a copy of its PID there.
        cp /run/munge/munged.pid "$DIR/run/munged.pid"
    fi

    # MariaDB on a private datadir and port; it does not daemonize itself.
    mariadb-install-db --user=root --datadir="$DIR/mysql" --skip-test-db \
        --auth-root-authentication-method=socket >"$DIR/log/mariadb-install.log" 2>&1
    setsid -f mariadbd --no-defaults --user=root --datadir="$DIR/mysql" \
        --socket="$DIR/run/mysql.sock" --pid-file="$DIR/run/mariadb.pid" \
        --port="$DB_PORT" --bind-address=127.0.0.1 --log-error="$DIR/log/mariadb.err" \
        </dev/null >/dev/null 2>&1
    wait_for 30 MariaDB mariadb --socket="$DIR/run/mysql.sock" -e "SELECT 1"
    mariadb --socket="$DIR/run/mysql.sock" -e "CREATE DATABASE slurm_acct_db;
        CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY '$DB_PASS';
        GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';"

    slurmdbd
    wait_for 30 slurmdbd sacctmgr -n list cluster
    # The cluster must exist in the database before slurmctld registers with it; the
    # account is the one profiles/slurm names, so the profile's account is checked for real.
    sacctmgr -i add cluster "$CLUSTER" >/dev/null
    sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" \
        description="krocktrav test account" >/dev/null
    sacctmgr -i add user "$(id -un)" account="$ACCOUNT" cluster="$CLUSTER" >/dev/null

    slurmctld
    wait_for 30 slurmctld scontrol ping
    slurmd
    wait_for 60 "node $HOST" bash -c "sinfo -h -N -o %T | grep -qx idle"
    timeout 30 srun -A "$ACCOUNT" -p "$PARTITION" -t 1 true \
        || die "srun smoke test failed (logs in $DIR/log/)"
    log "up in $((SECONDS - t0)) s: cluster $CLUSTER, node $HOST ($CPUS CPUs, $MEM_MB MB)," \
        "partition $PARTITION, account $ACCOUNT, state in $DIR"
}

cmd_stop() {
    local d p i stopped=0
    for d in "${DAEMONS[@]}"; do
        p="$(pid_of "$d")"
        [[ -n $p ]] || continue
        kill "$p" 2>/dev/null || true
        for ((i = 0; i < 100; i++)); do
            kill -0 "$p" 2>/dev/null || break
            sleep 0.1
        done
        if kill -0 "$p" 2>/dev/null; then
            log "$d ($p) did not stop in 10 s, killing it"
            kill -9 "$p" 2>/dev/null || true
        fi
        stopped=$((stopped + 1))
    done
    # Jobs still running under slurmd were its children: slurmstepd exits with it.
    for f in slurm.conf slurmdbd.conf; do
        [[ "$(readlink "$ETC/$f" 2>/dev/null || true)" == "$DIR/etc/$f" ]] && rm -f "$ETC/$f"
    done
    log "stopped $stopped daemon(s)"
}

cmd_status() {
    local d p ok=0
    for d in "${DAEMONS[@]}"; do
        p="$(pid_of "$d")"
        if [[ -n $p ]]; then
            echo "$d: running ($p)"
        elif [[ $d == munged ]] && (munge -n | unmunge) >/dev/null 2>&1; then
            echo "$d: the host's"
        else
            echo "$d: not running"
            ok=1
        fi
    done
    [[ $ok -eq 0 ]] || return 1
    sinfo -h -o "partition %P: %a, nodes %D %T" || return 1
}

case "${1:-}" in
    install) cmd_install ;;
    start) cmd_start ;;
    stop) cmd_stop ;;
    status) cmd_status ;;
    *) echo "usage: $0 install|start|stop|status" >&2; exit 2 ;;
esac
