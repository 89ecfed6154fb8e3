#!/usr/bin/env bash
# A single-node Slurm on this machine, for testing the workflow's SLURM profile for real
# (tests/test_slurm.py; docs/workflow.md, "Testing on a real Slurm"):
#
#   scripts/slurm_local.sh start DIR   # install if missing, configure and start
#   scripts/slurm_local.sh stop DIR    # stop every daemon this script started (by PID)
#
# Debian's slurm-wlm (slurmctld + slurmd) with munge. Everything lives under DIR: the
# configuration, the munge key and socket, state, spool and logs, and DIR/pids, the PIDs of
# the daemons started. The configuration is also linked from /etc/slurm/slurm.conf (only
# when that file is absent; the link is removed on stop): the SLURM executor plugin
# deletes every SLURM_* variable, SLURM_CONF included, before its jobs call srun, so the
# default path is the one the job steps can find. Ports: SLURM_LOCAL_PORT (default 16817) and the next one. No
# accounting database: the SLURM executor plugin queries job status with squeue
# (MinJobAge=600 keeps finished jobs visible to it; see docs/workflow.md for why sacct is
# not needed). The node advertises SLURM_LOCAL_CPUS CPUs (default 8, more than this
# machine may have, so that the profile's 4-thread render jobs fit) and the memory the
# machine has. Needs root (apt-get, daemons running as root).
set -euo pipefail

cmd="${1:-}"
dir="${2:-}"
if [ -z "$cmd" ] || [ -z "$dir" ]; then
    echo "usage: $0 start|stop|status DIR" >&2
    exit 2
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
port="${SLURM_LOCAL_PORT:-16817}"
cpus="${SLURM_LOCAL_CPUS:-8}"

install() {
    local missing=()
    command -v slurmctld >/dev/null || missing+=(slurmctld)
    command -v slurmd >/dev/null || missing+=(slurmd)
    command -v sbatch >/dev/null || missing+=(slurm-client)
    command -v munged >/dev/null || missing+=(munge)
    if [ "${#missing[@]}" -gt 0 ]; then
        echo "slurm_local: installing ${missing[*]} with apt-get" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >&2
    fi
}

wait_for() {  # wait_for SECONDS COMMAND...: poll until COMMAND succeeds
    local limit="$1"; shift
    local t=0
    until "$@" >/dev/null 2>&1; do
        sleep 0.5
        t=$((t + 1))
        if [ "$t" -ge $((limit * 2)) ]; then
            return 1
        fi
    done
}

start() {
    if [ -s "$dir/pids" ]; then
        echo "slurm_local: $dir/pids exists; stop the running cluster first" >&2
        exit 1
    fi
    install
    local host mem
    host="$(hostname -s)"
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
    mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
    chmod 700 "$dir/munge"
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chmod 400 "$dir/munge/munge.key"
    cat > "$dir/slurm.conf" <<EOF
# Written by scripts/slurm_local.sh: one node, everything under $dir.
ClusterName=volpipe-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    if [ -e /etc/slurm/slurm.conf ] || [ -L /etc/slurm/slurm.conf ]; then
        echo "slurm_local: /etc/slurm/slurm.conf exists (another Slurm?); not touching it" >&2
        exit 1
    fi
    mkdir -p /etc/slurm
    ln -s "$dir/slurm.conf" /etc/slurm/slurm.conf
    echo "$dir/slurm.conf" > "$dir/linked"
    export SLURM_CONF="$dir/slurm.conf"
    : > "$dir/pids"
    munged --force --key-file "$dir/munge/munge.key" --socket "$dir/munge/munge.socket" \
        --pid-file "$dir/munge/munged.pid" --log-file "$dir/log/munged.log" \
        --seed-file "$dir/munge/munge.seed"
    wait_for 10 test -s "$dir/munge/munged.pid"
    echo "munged $(cat "$dir/munge/munged.pid")" >> "$dir/pids"
    slurmctld -f "$dir/slurm.conf"
    wait_for 20 test -s "$dir/slurmctld.pid"
    echo "slurmctld $(cat "$dir/slurmctld.pid")" >> "$dir/pids"
    slurmd -f "$dir/slurm.conf" -N "$host"
    wait_for 20 test -s "$dir/slurmd.pid"
    echo "slurmd $(cat "$dir/slurmd.pid")" >> "$dir/pids"
    if ! wait_for 60 sh -c "sinfo -h -N -o %t | grep -Eq '^(idle|mix|alloc)'"; then
        echo "slurm_local: the node did not come up; logs in $dir/log" >&2
        sinfo -N >&2 || true
        tail -20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
        stop
        exit 1
    fi
    echo "slurm_local: up (config $dir/slurm.conf, linked from /etc/slurm/slurm.conf; PIDs in $dir/pids)" >&2
}

stop() {
    if [ ! -f "$dir/pids" ]; then
        return 0
    fi
    # Newest first: slurmd, slurmctld, then munged.
    tac "$dir/pids" | while read -r name pid; do
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid" || true
            for _ in $(seq 1 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
            if kill -0 "$pid" 2>/dev/null; then
                echo "slurm_local: $name ($pid) did not stop on TERM; sending KILL" >&2
                kill -KILL "$pid" || true
            fi
        fi
    done
    rm -f "$dir/pids"
    if [ -f "$dir/linked" ] && [ "$(readlink /etc/slurm/slurm.conf)" = "$(cat "$dir/linked")" ]; then
        rm -f /etc/slurm/slurm.conf "$dir/linked"
    fi
    echo "slurm_local: stopped" >&2
}

case "$cmd" in
    start) start ;;
    stop) stop ;;
    status) export SLURM_CONF="$dir/slurm.conf"; cat "$dir/pids" 2>/dev/null; sinfo -N ;;
    *) echo "usage: $0 start|stop|status DIR" >&2; exit 2 ;;
esac
