#!/usr/bin/env bash
# Stop the single-node Slurm cluster started by tests/slurm/start.sh.
#
# Cancels the cluster's jobs, then kills exactly the daemons whose PID files start.sh left
# in the state dir (slurmd, slurmctld, munged), after checking each PID still names that
# daemon. Idempotent: nothing to stop is not an error.
# `--slurm-only` leaves munged running (start.sh uses it to restart on a new config).
#
# Environment: BBI_SLURM_STATE (default /tmp/bbi-slurm), as for start.sh.
set -euo pipefail

# shellcheck source=tests/slurm/common.sh
. "$(dirname "$0")/common.sh"
log() { echo "slurm/stop.sh: $*" >&2; }

stop() { # stop PIDFILE NAME
    local pid
    if ! alive "$1" "$2"; then
        rm -f "$1"
        return 0
    fi
    pid=$(cat "$1")
    log "stopping $2 (pid $pid)"
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 100); do
        [ -d "/proc/$pid" ] || break
        sleep 0.1
    done
    if [ -d "/proc/$pid" ]; then
        log "$2 (pid $pid) ignored SIGTERM for 10 s: SIGKILL"
        kill -KILL "$pid" 2>/dev/null || true
    fi
    rm -f "$1"
}

# Jobs still running would leave slurmstepd processes behind: cancel them while the
# controller is up and give them a bounded moment to end.
if alive "$STATE/slurmctld.pid" slurmctld; then
    scancel --quiet --full "--user=$(id -un)" 2>/dev/null || true
    for _ in $(seq 50); do
        [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
        sleep 0.2
    done
fi

stop "$STATE/slurmd.pid" slurmd
stop "$STATE/slurmctld.pid" slurmctld
if [ "${1:-}" != "--slurm-only" ]; then
    stop "$STATE/munge/munged.pid" munged
fi
log "stopped"
