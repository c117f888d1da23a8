#!/usr/bin/env bash
# Start a single-node Slurm cluster on this machine (for bbi's Slurm end-to-end tests).
#
# Installs Debian's slurm-wlm and munge when absent, writes /etc/slurm/slurm.conf for one
# node (localhost, all CPUs), starts munged, slurmctld and slurmd as root without systemd
# or cgroups, records their PID files in the state dir and waits (bounded) until the node
# is idle. Idempotent: daemons already started by this script are left running.
# Stop with tests/slurm/stop.sh (kills exactly the recorded PIDs).
#
# Environment: BBI_SLURM_STATE (default /tmp/bbi-slurm): state dir (PID files, logs, spool).
#              BBI_SLURM_WAIT_S (default 60): how long to wait for the node to be idle.
set -euo pipefail

# shellcheck source=tests/slurm/common.sh
. "$(dirname "$0")/common.sh"
WAIT_S=${BBI_SLURM_WAIT_S:-60}
CONF=/etc/slurm/slurm.conf
MARKER="# Written by bbi tests/slurm/start.sh"

log() { echo "slurm/start.sh: $*" >&2; }
die() { log "error: $*"; exit 1; }

[ "$(id -u)" -eq 0 ] || die "must run as root (installs packages and runs slurmd)"

# --- Install -------------------------------------------------------------------------
if ! command -v sbatch >/dev/null || ! command -v slurmctld >/dev/null \
    || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    # Another apt run (a teammate's, CI's) may hold the dpkg lock: wait for it.
    apt-get -o DPkg::Lock::Timeout=300 update -qq
    apt-get -o DPkg::Lock::Timeout=300 install -y -qq slurm-wlm munge >/dev/null
fi

# --- Configuration -------------------------------------------------------------------
mkdir -p "$STATE/ctld" "$STATE/slurmd" "$STATE/munge" /etc/slurm
chown munge:munge "$STATE/munge"
chmod 0700 "$STATE/munge"

if [ -e "$CONF" ] && ! grep -qF "$MARKER" "$CONF"; then
    die "$CONF exists and was not written by this script; refusing to overwrite it"
fi
cpus=$(nproc)
# Jobs that ask for --mem are checked against RealMemory (default 1 MB): declare 90% of RAM.
mem_mb=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
new_conf=$(cat <<CONF_EOF
$MARKER; state in $STATE.
ClusterName=bbi
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
# Tests wait on job chains: run the main scheduling loop every second (default 60 s).
SchedulerParameters=sched_interval=1
# Finished jobs stay visible to scontrol/squeue this long (there is no accounting).
MinJobAge=600
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF_EOF
)
conf_changed=0
if [ ! -e "$CONF" ] || [ "$(cat "$CONF")" != "$new_conf" ]; then
    printf '%s\n' "$new_conf" >"$CONF"
    conf_changed=1
fi

# --- munged --------------------------------------------------------------------------
if [ ! -s /etc/munge/munge.key ]; then
    log "creating /etc/munge/munge.key"
    install -d -o munge -g munge -m 0700 /etc/munge
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key
install -d -o munge -g munge -m 0755 /run/munge
install -d -o munge -g munge -m 0700 /var/lib/munge /var/log/munge

munge_ok() { munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; }
if alive "$STATE/munge/munged.pid" munged; then
    log "munged already running (pid $(cat "$STATE/munge/munged.pid"))"
elif munge_ok; then
    log "using a munged that this script did not start"
else
    log "starting munged"
    runuser -u munge -- munged --pid-file="$STATE/munge/munged.pid" \
        --log-file="$STATE/munge/munged.log"
    for _ in $(seq 50); do munge_ok && break; sleep 0.1; done
    munge_ok || die "munged does not answer; see $STATE/munge/munged.log"
fi

# --- slurmctld and slurmd ------------------------------------------------------------
# A changed configuration needs fresh daemons: stop ours first.
if [ "$conf_changed" = 1 ] && { alive "$STATE/slurmctld.pid" slurmctld \
    || alive "$STATE/slurmd.pid" slurmd; }; then
    log "configuration changed: restarting slurm daemons"
    bash "$(dirname "$0")/stop.sh" --slurm-only
fi
if alive "$STATE/slurmctld.pid" slurmctld; then
    log "slurmctld already running (pid $(cat "$STATE/slurmctld.pid"))"
else
    log "starting slurmctld"
    # -c: start with no jobs from an earlier cluster (job ids do not matter to bbi).
    slurmctld -c
fi
if alive "$STATE/slurmd.pid" slurmd; then
    log "slurmd already running (pid $(cat "$STATE/slurmd.pid"))"
else
    log "starting slurmd"
    # The host name is not "localhost": name the node explicitly.
    slurmd -N localhost
fi

# --- Wait for the node ---------------------------------------------------------------
state=""
for _ in $(seq $((WAIT_S * 4))); do
    state=$(sinfo -h -n localhost -o %t 2>/dev/null || true)
    case "$state" in
        idle | mix | alloc) break ;;
        down* | drain* | drng*) scontrol update nodename=localhost state=resume 2>/dev/null || true ;;
    esac
    sleep 0.25
done
case "$state" in
    idle | mix | alloc) ;;
    *) die "node localhost not ready after ${WAIT_S}s (state '${state}'); logs in $STATE" ;;
esac
log "cluster up: node localhost $state, $cpus CPUs; pids munged=$(cat "$STATE/munge/munged.pid" 2>/dev/null || echo external) slurmctld=$(cat "$STATE/slurmctld.pid") slurmd=$(cat "$STATE/slurmd.pid")"
