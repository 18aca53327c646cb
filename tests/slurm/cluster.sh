#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for the workflow's SLURM end-to-end test
# (tests/slurm/test_slurm_e2e.py; docs/pipeline.md "Running on a SLURM cluster").
#
#   tests/slurm/cluster.sh start    as root: install Debian's slurm-wlm, slurmdbd, munge and
#                                    mariadb-server if missing, write the configuration, start
#                                    munged, MariaDB, slurmdbd, slurmctld and slurmd, and wait
#                                    until the node is idle
#   tests/slurm/cluster.sh stop     stop every daemon this script started
#   tests/slurm/cluster.sh status   sinfo of the cluster
#
# It writes /etc/slurm/slurm.conf and /etc/slurm/slurmdbd.conf, where SLURM's commands look
# without being told (a job's nested `srun` is started by the executor plugin with every SLURM_*
# variable but a few removed, SLURM_CONF among them), and refuses to touch such files that it did
# not write: a machine with its own SLURM is left alone. Everything else (the daemons' state,
# the database, logs, pid files) lives under $CLUSTER_DIR (default /tmp/critic-landscape-slurm).
# `stop` removes the two files again.
#
# Choices, and why:
# - one node, localhost, with the machine's cores and 80 % of its memory, one partition
#   `debug` (the default): the smallest real scheduler that queues, runs and accounts jobs;
# - select/cons_tres with CR_Core_Memory: cores and memory are consumable, so --mem and
#   --cpus-per-task decide what runs at once, as on a site;
# - jobacct_gather/linux with OverMemoryKill: a job step over its --mem is killed, so the
#   profile's mem_mb is enforced, not only recorded;
# - accounting through slurmdbd on a private MariaDB (127.0.0.1:3307, data under $CLUSTER_DIR):
#   the executor plugin reads job states with `sacct`, which answers only from slurmdbd ("Slurm
#   accounting storage is disabled" without it), and checks an account with `sacctmgr`; the
#   account `ci` holds root, as a site's account holds its users;
# - proctrack/linuxproc and task/none: no cgroup hierarchy is needed (containers and CI
#   machines often have none writable).
set -euo pipefail

CLUSTER_DIR=${CLUSTER_DIR:-/tmp/critic-landscape-slurm}
CONF=/etc/slurm/slurm.conf
DBD_CONF=/etc/slurm/slurmdbd.conf
MARK="# written by critic-landscape's tests/slurm/cluster.sh"
SOCK=$CLUSTER_DIR/run/mysqld.sock

die() {
    echo "cluster.sh: $*" >&2
    exit 1
}

# wait_for SECONDS COMMAND...: run COMMAND every second until it succeeds.
wait_for() {
    local n=$1
    shift
    for _ in $(seq "$n"); do
        "$@" >/dev/null 2>&1 && return 0
        sleep 1
    done
    return 1
}

install_packages() {
    local need=()
    command -v munged >/dev/null || need+=(munge)
    command -v slurmctld >/dev/null || need+=(slurmctld)
    command -v slurmd >/dev/null || need+=(slurmd)
    command -v sbatch >/dev/null || need+=(slurm-client)
    command -v slurmdbd >/dev/null || need+=(slurmdbd)
    command -v mariadbd >/dev/null || need+=(mariadb-server)
    [ ${#need[@]} -eq 0 ] && return 0
    command -v apt-get >/dev/null || die "SLURM is not installed and this machine has no apt-get"
    echo "cluster.sh: installing ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q "${need[@]}" >"$CLUSTER_DIR/apt.log" 2>&1 ||
        { apt-get update -q >>"$CLUSTER_DIR/apt.log" 2>&1 &&
            apt-get install -y -q "${need[@]}" >>"$CLUSTER_DIR/apt.log" 2>&1; } ||
        die "installing ${need[*]} failed: see $CLUSTER_DIR/apt.log"
}

write_config() {
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.8}' /proc/meminfo)
    mkdir -p "$CLUSTER_DIR"/{state,spool,log,run} /etc/slurm
    for f in "$CONF" "$DBD_CONF"; do
        [ ! -e "$f" ] || head -n 1 "$f" | grep -qxF "$MARK" ||
            die "$f exists and was not written by this script: this machine has its own SLURM"
    done
    cat >"$CONF" <<EOF
$MARK
ClusterName=critic-landscape
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$CLUSTER_DIR/state
SlurmdSpoolDir=$CLUSTER_DIR/spool
SlurmctldPidFile=$CLUSTER_DIR/run/slurmctld.pid
SlurmdPidFile=$CLUSTER_DIR/run/slurmd.pid
SlurmctldLogFile=$CLUSTER_DIR/log/slurmctld.log
SlurmdLogFile=$CLUSTER_DIR/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=task=2
JobAcctGatherParams=OverMemoryKill
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=6819
JobCompType=jobcomp/none
ReturnToService=2
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    cat >"$DBD_CONF" <<EOF
$MARK
DbdHost=$host
DbdAddr=127.0.0.1
DbdPort=6819
SlurmUser=root
AuthType=auth/munge
PidFile=$CLUSTER_DIR/run/slurmdbd.pid
LogFile=$CLUSTER_DIR/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=3307
StorageUser=slurm
StoragePass=slurm-ci
StorageLoc=slurm_acct_db
EOF
    chmod 600 "$DBD_CONF" # slurmdbd refuses a configuration others can read
}

start_database() {
    local db=$CLUSTER_DIR/mysql
    if [ ! -d "$db/mysql" ]; then
        mariadb-install-db --user=root --datadir="$db" --auth-root-authentication-method=socket \
            >"$CLUSTER_DIR/log/mariadb-install.log" 2>&1 ||
            die "mariadb-install-db failed: see $CLUSTER_DIR/log/mariadb-install.log"
    fi
    mariadbd --user=root --datadir="$db" --socket="$SOCK" --port=3307 --bind-address=127.0.0.1 \
        --pid-file="$CLUSTER_DIR/run/mariadbd.pid" --log-error="$CLUSTER_DIR/log/mariadb.log" \
        --innodb-buffer-pool-size=64M </dev/null >/dev/null 2>&1 &
    wait_for 60 mariadb --socket="$SOCK" -e "select 1" ||
        die "MariaDB did not answer within 60 s: see $CLUSTER_DIR/log/mariadb.log"
    mariadb --socket="$SOCK" <<EOF
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'slurm-ci';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
EOF
}

running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

start() {
    [ "$(id -u)" -eq 0 ] || die "starting the cluster needs root (its daemons run as root here)"
    mkdir -p "$CLUSTER_DIR"
    ! running "$CLUSTER_DIR/run/slurmctld.pid" ||
        die "a cluster from $CLUSTER_DIR is already running: '$0 stop' first"
    install_packages
    write_config
    [ -s /etc/munge/munge.key ] || die "/etc/munge/munge.key is missing (the munge package makes it)"
    # munge's default socket: SLURM's clients use it for slurmdbd whatever AuthInfo says. A munged
    # that already answers there (the machine's own) is used, not replaced.
    if ! munge -n </dev/null >/dev/null 2>&1; then
        mkdir -p /run/munge
        munged --force --pid-file="$CLUSTER_DIR/run/munged.pid" \
            --log-file="$CLUSTER_DIR/log/munged.log" --seed-file="$CLUSTER_DIR/run/munged.seed" ||
            die "munged did not start: see $CLUSTER_DIR/log/munged.log"
    fi
    start_database
    slurmdbd || die "slurmdbd did not start: see $CLUSTER_DIR/log/slurmdbd.log"
    wait_for 60 timeout 5 sacctmgr -n list cluster ||
        die "slurmdbd did not answer within 60 s: see $CLUSTER_DIR/log/slurmdbd.log"
    sacctmgr -i add cluster critic-landscape >/dev/null || true # exists on a restart
    sacctmgr -i add account ci description=ci organization=ci >/dev/null || true
    sacctmgr -i add user root account=ci defaultaccount=ci >/dev/null || true
    slurmctld -i -f "$CONF" || die "slurmctld did not start: see $CLUSTER_DIR/log/slurmctld.log"
    slurmd -f "$CONF" || die "slurmd did not start: see $CLUSTER_DIR/log/slurmd.log"
    local state=""
    for _ in $(seq 60); do
        state=$(sinfo -h -o %T 2>/dev/null || true)
        [ "$state" = idle ] && break
        sleep 1
    done
    [ "$state" = idle ] || {
        tail -n 20 "$CLUSTER_DIR"/log/slurm*.log >&2
        die "the node is '${state:-unreachable}', not idle, after 60 s"
    }
    echo "cluster.sh: node $(hostname -s) idle ($(nproc) cores, partition debug, account ci)"
}

stop() {
    local name file pid
    for name in slurmd slurmctld slurmdbd mariadbd munged; do
        file=$CLUSTER_DIR/run/$name.pid
        pid=$(cat "$file" 2>/dev/null || true)
        [ -n "$pid" ] || continue
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 40); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.5
        done
        kill -9 "$pid" 2>/dev/null || true
        rm -f "$file"
    done
    for f in "$CONF" "$DBD_CONF"; do
        [ -e "$f" ] && head -n 1 "$f" | grep -qxF "$MARK" && rm -f "$f"
    done
    echo "cluster.sh: stopped"
}

case "${1:-}" in
start) start ;;
stop) stop ;;
status) sinfo ;;
*) die "usage: $0 start|stop|status" ;;
esac
