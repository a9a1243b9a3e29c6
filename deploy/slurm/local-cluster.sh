#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for trying the job scripts beside it (and for
# scripts/scale-out-check.sh): munged, slurmctld and slurmd as root, without systemd or cgroups,
# their config, keys, state, logs and pid files under one directory this script owns.
#
#   eval "$(deploy/slurm/local-cluster.sh start)"   # installs slurm-wlm and munge if missing
#   sbatch ...; squeue; sinfo
#   deploy/slurm/local-cluster.sh stop               # ends exactly the daemons start started
#
# The directory is $BEAMSEG_SLURM_DIR (default /tmp/beamseg-slurm); the ports are
# $BEAMSEG_SLURM_PORT and the one after it (default 16817, 16818). Messages go to stderr;
# start's last line on stdout is `export SLURM_CONF=PATH`.
set -euo pipefail

DIR=${BEAMSEG_SLURM_DIR:-/tmp/beamseg-slurm}
PORT=${BEAMSEG_SLURM_PORT:-16817}
CONF=$DIR/slurm.conf
MARK=$DIR/.beamseg-local-cluster
DAEMONS=(slurmd slurmctld munged)

say() { echo "local-cluster: $*" >&2; }
die() { say "$*"; exit 1; }
pidfile() { echo "$DIR/run/$1.pid"; }

# The pid in $1's pid file, if that process is alive.
alive() {
    local f pid
    f=$(pidfile "$1")
    [ -s "$f" ] || return 1
    pid=$(cat "$f")
    kill -0 "$pid" 2>/dev/null && echo "$pid"
}

install_packages() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null \
        && command -v sbatch >/dev/null; then
        return
    fi
    [ "$(id -u)" = 0 ] || die "slurm-wlm and munge are missing; run as root to install them"
    say "installing slurm-wlm and munge"
    # The packages' own services are not started: this script runs its own daemons.
    local policy=/usr/sbin/policy-rc.d made=""
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod +x "$policy" && made=1
    fi
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
    [ -n "$made" ] && rm -f "$policy"
    return 0
}

write_config() {
    local host node cpus mem
    host=$(hostname -s)
    # The node as slurmd sees this machine (CPUs, sockets, cores, threads, memory), on loopback.
    node=$(slurmd -C 2>/dev/null | head -n 1)
    [[ $node == NodeName=* ]] || die "slurmd -C did not describe this machine: $node"
    cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node")
    mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node")
    node=$(sed -e "s/^NodeName=[^ ]*/NodeName=$host NodeAddr=127.0.0.1/" <<<"$node")
    cat >"$CONF" <<EOF
# Written by deploy/slurm/local-cluster.sh: a one-node cluster on $host.
ClusterName=beamseg
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/munge/munge.socket.2
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$(pidfile slurmctld)
SlurmdPidFile=$(pidfile slurmd)
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
$node State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    say "node $host: $cpus CPUs, $mem MB"
}

start() {
    [ "$(id -u)" = 0 ] || die "start runs the daemons as root (SlurmUser=root)"
    for d in "${DAEMONS[@]}"; do
        if pid=$(alive "$d"); then die "$d is already running (pid $pid); run stop first"; fi
    done
    install_packages
    if [ -e "$DIR" ] && [ ! -e "$MARK" ]; then
        die "$DIR exists and is not this script's; set BEAMSEG_SLURM_DIR to another directory"
    fi
    rm -rf "$DIR"
    mkdir -p "$DIR"/{munge,run,log,state,spool}
    touch "$MARK"
    chmod 700 "$DIR/munge"
    head -c 1024 /dev/urandom >"$DIR/munge/munge.key"
    chmod 400 "$DIR/munge/munge.key"
    write_config
    # --force: munged refuses a key or socket directory it did not set up otherwise.
    munged --force --key-file="$DIR/munge/munge.key" --socket="$DIR/munge/munge.socket.2" \
        --pid-file="$(pidfile munged)" --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge/seed"
    wait_for_pid munged
    slurmctld -c -f "$CONF"
    wait_for_pid slurmctld
    slurmd -f "$CONF"
    wait_for_pid slurmd
    export SLURM_CONF=$CONF
    local state="" i
    for i in $(seq 1 120); do
        state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1 || true)
        if [ "$state" = idle ]; then break; fi
        sleep 0.5
    done
    if [ "$state" != idle ]; then
        say "the node is '${state:-unknown}', not idle, after 60 s; logs in $DIR/log"
        stop
        exit 1
    fi
    say "one node idle; config $CONF"
    echo "export SLURM_CONF=$CONF"
}

wait_for_pid() {
    local i
    for i in $(seq 1 100); do
        if alive "$1" >/dev/null; then return 0; fi
        sleep 0.1
    done
    say "$1 did not start; its log: $DIR/log/$1.log"
    tail -n 20 "$DIR/log/$1.log" >&2 2>/dev/null || true
    stop
    exit 1
}

stop() {
    if [ ! -e "$MARK" ]; then
        say "no cluster of this script's in $DIR"
        return 0
    fi
    # Jobs still running are ended by Slurm itself, before the daemons that track them.
    if alive slurmctld >/dev/null; then
        SLURM_CONF=$CONF scancel --full --quiet --user=root 2>/dev/null || true
        for _ in $(seq 1 50); do
            [ -z "$(SLURM_CONF=$CONF squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    local d pid
    for d in "${DAEMONS[@]}"; do
        if pid=$(alive "$d"); then
            kill "$pid"
            for _ in $(seq 1 100); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid"; fi
            say "stopped $d (pid $pid)"
        fi
        rm -f "$(pidfile "$d")"
    done
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
