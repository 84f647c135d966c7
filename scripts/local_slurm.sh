#!/usr/bin/env bash
# A single-node Slurm on this machine, for testing sweeps (docs/sweeps.md, STACK.md).
#
#   scripts/local_slurm.sh start    install slurm-wlm + munge if missing (needs root and apt),
#                                   start munged, slurmctld and slurmd, wait for the node to be idle
#   scripts/local_slurm.sh status   daemons and sinfo
#   scripts/local_slurm.sh stop     stop the daemons this script started (by their pid files)
#
# Everything lives in $SW_SLURM_DIR (default /tmp/sw-slurm): slurm.conf, state, spool, logs and pid
# files. Then `export SLURM_CONF=$SW_SLURM_DIR/slurm.conf` for sbatch/squeue/sinfo. Each command
# can be repeated: `start` on a running cluster only checks it, `stop` on a stopped one does
# nothing. Ports: $SW_SLURM_PORT (slurmctld, default 6817) and the next one (slurmd).
set -euo pipefail

DIR=${SW_SLURM_DIR:-/tmp/sw-slurm}
PORT=${SW_SLURM_PORT:-6817}
WAIT=${SW_SLURM_WAIT:-60}
CONF="$DIR/slurm.conf"
NODE=localhost

die() { echo "local_slurm: error: $*" >&2; exit 1; }
say() { echo "local_slurm: $*" >&2; }

alive() {  # alive PIDFILE: the pid in the file names a running process
    [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

install_if_missing() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null
    then
        return
    fi
    [ "$(id -u)" -eq 0 ] || die "slurm-wlm/munge are not installed and this is not root: install \
them with 'apt-get install slurm-wlm munge' as root"
    command -v apt-get >/dev/null || die "slurm-wlm/munge are not installed and there is no apt-get"
    say "installing slurm-wlm and munge (apt-get update first)"
    apt-get update -qq >/dev/null || die "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null \
        || die "apt-get install slurm-wlm munge failed"
}

start_munge() {
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        return  # a munged is already serving the default socket (ours or the system's)
    fi
    [ -s /etc/munge/munge.key ] || {
        say "creating /etc/munge/munge.key"
        if command -v mungekey >/dev/null; then mungekey --create --force >/dev/null
        else create-munge-key -f >/dev/null; fi
    }
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown -R munge:munge /run/munge /var/log/munge /var/lib/munge /etc/munge 2>/dev/null || true
    chmod 0700 /etc/munge 2>/dev/null || true
    if id munge >/dev/null 2>&1 && command -v runuser >/dev/null; then
        runuser -u munge -- munged || die "munged did not start (see /var/log/munge/munged.log)"
    else
        munged --force || die "munged did not start (see /var/log/munge/munged.log)"
    fi
    for _ in $(seq 50); do
        if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
            cp /run/munge/munged.pid "$DIR/munged.pid" 2>/dev/null || true
            return
        fi
        sleep 0.1
    done
    die "munged started but 'munge -n | unmunge' fails (see /var/log/munge/munged.log)"
}

write_conf() {
    local cpus mem
    cpus=$(nproc)
    # Slurm drains a node whose real memory is below the configured one: stay under it.
    mem=$(awk '/MemTotal/ {m = int($2 / 1024) - 1024; print (m > 20000 ? 20000 : m)}' /proc/meminfo)
    mkdir -p "$DIR/state" "$DIR/spool"
    cat >"$CONF" <<CONF
# Written by scripts/local_slurm.sh: a one-node cluster for sweep tests.
ClusterName=swlocal
SlurmctldHost=$NODE
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
SlurmUser=root
SlurmdUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
NodeName=$NODE CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
}

node_state() {
    SLURM_CONF="$CONF" timeout 10 sinfo -h -n "$NODE" -o %T 2>/dev/null | head -n1 || true
}

wait_idle() {
    local state=""
    for _ in $(seq $((WAIT * 2))); do
        state=$(node_state)
        case "$state" in
            idle|mixed|allocated|completing) return 0 ;;
            down*|drain*|drained*)
                SLURM_CONF="$CONF" timeout 10 scontrol update nodename="$NODE" state=resume \
                    >/dev/null 2>&1 || true ;;
        esac
        sleep 0.5
    done
    die "node '$NODE' is not idle after ${WAIT}s (state '${state:-unknown}'); see $DIR/slurmctld.log \
and $DIR/slurmd.log"
}

cmd_start() {
    install_if_missing
    mkdir -p "$DIR"
    if alive "$DIR/slurmctld.pid" && alive "$DIR/slurmd.pid"; then
        say "already running ($DIR)"
    else
        start_munge
        write_conf
        if ! alive "$DIR/slurmctld.pid"; then
            slurmctld -f "$CONF" || die "slurmctld failed to start; see $DIR/slurmctld.log"
        fi
        if ! alive "$DIR/slurmd.pid"; then
            slurmd -f "$CONF" || die "slurmd failed to start; see $DIR/slurmd.log"
        fi
    fi
    wait_idle
    say "node $NODE is $(node_state)"
    echo "export SLURM_CONF=$CONF"
}

stop_one() {  # stop_one NAME PIDFILE
    local pid
    if alive "$2"; then
        pid=$(cat "$2")
        kill "$pid"
        for _ in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid" 2>/dev/null || true; fi
        say "stopped $1 (pid $pid)"
    fi
    rm -f "$2"
}

cmd_stop() {
    stop_one slurmd "$DIR/slurmd.pid"
    stop_one slurmctld "$DIR/slurmctld.pid"
    stop_one munged "$DIR/munged.pid"  # only if this script started it
}

cmd_status() {
    local rc=0
    for d in slurmctld slurmd munged; do
        if alive "$DIR/$d.pid"; then echo "$d: running (pid $(cat "$DIR/$d.pid"))"
        else echo "$d: not running (from $DIR)"; [ "$d" = munged ] || rc=1; fi
    done
    if [ $rc -eq 0 ]; then
        SLURM_CONF="$CONF" timeout 10 sinfo || rc=1
        echo "export SLURM_CONF=$CONF"
    fi
    return $rc
}

case "${1:-}" in
    start) cmd_start ;;
    stop) cmd_stop ;;
    status) cmd_status ;;
    *) echo "usage: $0 start|stop|status   (scratch folder: \$SW_SLURM_DIR, default /tmp/sw-slurm)" >&2
       exit 2 ;;
esac
