# Shared by start.sh and stop.sh (sourced): the state dir and the PID-file check.

# State dir: PID files, logs, spool. Environment: BBI_SLURM_STATE (default /tmp/bbi-slurm).
STATE=${BBI_SLURM_STATE:-/tmp/bbi-slurm}

# A PID file names one of our daemons when the process is alive and has the expected name
# (guards against a stale file whose PID was reused).
alive() { # alive PIDFILE NAME
    local pid
    [ -s "$1" ] || return 1
    pid=$(cat "$1")
    [ -r "/proc/$pid/comm" ] && [ "$(cat "/proc/$pid/comm")" = "$2" ]
}
