#!/usr/bin/env bash
# Stops the single-node Slurm started by start.sh (slurmd, slurmctld, munged), by their pid
# files. Jobs still running are killed with slurmd.
set -uo pipefail
for pidfile in /run/slurmd.pid /run/slurmctld.pid /run/munge/munged.pid; do
  if [[ -f "$pidfile" ]] && kill -0 "$(cat "$pidfile")" 2> /dev/null; then
    kill "$(cat "$pidfile")"
    for _ in $(seq 50); do kill -0 "$(cat "$pidfile")" 2> /dev/null || break; sleep 0.1; done
  fi
done
echo "slurm stop: done"
