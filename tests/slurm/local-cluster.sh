#!/bin/bash
# A real one-node Slurm cluster for tests, under one folder, started and stopped by hand
# (no systemd, no cgroups): its own munged with its own key and socket, slurmctld and
# slurmd in the foreground, every path under DIR, free ports. What was verified on this
# kind of machine and why each setting: ../shared/reference/SLURM-LOCAL.md.
#
#   tests/slurm/local-cluster.sh start DIR   # prints the SLURM_CONF to export; waits for the node
#   tests/slurm/local-cluster.sh stop DIR    # cancels jobs, stops the daemons it started (by PID)
#
# Needs the Debian packages slurm-wlm and munge (.ci/run installs them).
set -euo pipefail
cmd=${1:?start or stop}
dir=$(realpath -m "${2:?a folder}")

free_port() {
    python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()'
}

stop_pid() {
    local f=$1
    [ -f "$f" ] || return 0
    local pid
    pid=$(cat "$f")
    # Only a process whose command line names this folder (a recycled PID is left alone).
    if [ -r "/proc/$pid/cmdline" ] && tr '\0' ' ' < "/proc/$pid/cmdline" | grep -q "$dir"; then
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 1 50); do
            if ! kill -0 "$pid" 2>/dev/null || grep -q '^State:.*Z' "/proc/$pid/status" 2>/dev/null; then break; fi
            sleep 0.1
        done
        kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$f"
}

case $cmd in
start)
    mkdir -p "$dir"/{spool,state,log,munge}
    # munged refuses a socket folder that is not world-executable along its path.
    chmod 755 "$dir" "$dir/munge"
    host=$(hostname -s)
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chmod 400 "$dir/munge/munge.key"
    munged --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munge.seed" --force >/dev/null 2>&1
    hw=$(slurmd -C | head -1)
    cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$hw")
    boards=$(sed -n 's/.*Boards=\([0-9]*\).*/\1/p' <<<"$hw")
    sockets=$(sed -n 's/.*SocketsPerBoard=\([0-9]*\).*/\1/p' <<<"$hw")
    cores=$(sed -n 's/.*CoresPerSocket=\([0-9]*\).*/\1/p' <<<"$hw")
    threads=$(sed -n 's/.*ThreadsPerCore=\([0-9]*\).*/\1/p' <<<"$hw")
    mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
    cat > "$dir/slurm.conf" <<CONF
ClusterName=rbc-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket,cred_expire=10
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobContainerType=job_container/none
MpiDefault=none
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=1,sched_interval=2
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MailProg=/bin/true
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/jobcomp.txt
MinJobAge=600
ReturnToService=2
NodeName=$host NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus Boards=$boards SocketsPerBoard=$sockets CoresPerSocket=$cores ThreadsPerCore=$threads RealMemory=$((mem * 9 / 10)) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF=$dir/slurm.conf
    slurmctld -D -f "$SLURM_CONF" >"$dir/log/slurmctld.out" 2>&1 &
    echo $! > "$dir/slurmctld.own.pid"
    sleep 0.3
    slurmd -D -f "$SLURM_CONF" >"$dir/log/slurmd.out" 2>&1 &
    echo $! > "$dir/slurmd.own.pid"
    for _ in $(seq 1 100); do
        if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "SLURM_CONF=$SLURM_CONF"
            exit 0
        fi
        sleep 0.1
    done
    echo "local-cluster: the node did not come up; logs in $dir/log" >&2
    exit 1
    ;;
stop)
    export SLURM_CONF=$dir/slurm.conf
    if [ -f "$SLURM_CONF" ]; then
        scancel --quiet --full -u root 2>/dev/null || true
    fi
    stop_pid "$dir/slurmd.own.pid"
    stop_pid "$dir/slurmctld.own.pid"
    if [ -f "$dir/munge/munged.pid" ]; then
        pid=$(cat "$dir/munge/munged.pid")
        kill "$pid" 2>/dev/null || true
        rm -f "$dir/munge/munged.pid"
    fi
    ;;
*)
    echo "usage: $0 start|stop DIR" >&2
    exit 2
    ;;
esac
