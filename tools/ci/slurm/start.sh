#!/usr/bin/env bash
# Brings up footscan's single-node Slurm (munge, slurmctld, slurmd on localhost) with the
# configuration in this folder, without systemd. Idempotent: daemons already running are kept
# (slurm.conf is re-installed and `scontrol reconfigure` run if it changed). Run as root.
#   tools/ci/slurm/start.sh          # then: sinfo; srun hostname
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
[[ $(id -u) -eq 0 ]] || { echo "slurm start: run as root (CI is root)" >&2; exit 1; }
for tool in munged slurmctld slurmd sinfo; do
  command -v "$tool" > /dev/null || {
    echo "slurm start: $tool missing; run tools/install-deps.sh (munge slurmctld slurmd slurm-client)" >&2
    exit 1; }
done

running() { [[ -f "$1" ]] && kill -0 "$(cat "$1")" 2> /dev/null; }

# munge: a key (the Debian package makes one; create it if missing), then the daemon as munge.
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
if [[ ! -s /etc/munge/munge.key ]]; then
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
chmod 0700 /etc/munge; chmod 0400 /etc/munge/munge.key; chmod 0755 /run/munge
if ! running /run/munge/munged.pid; then
  runuser -u munge -- /usr/sbin/munged
fi
for _ in $(seq 50); do munge -n > /dev/null 2>&1 && break; sleep 0.1; done
munge -n | unmunge > /dev/null || { echo "slurm start: munge does not answer" >&2; exit 1; }

# Slurm: the repository's configuration, spool and log folders, the two daemons.
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
changed=0
if ! cmp -s "$here/slurm.conf" /etc/slurm/slurm.conf; then
  cp "$here/slurm.conf" /etc/slurm/slurm.conf
  changed=1
fi
if ! running /run/slurmctld.pid; then
  slurmctld
  changed=0
elif ((changed)); then
  scontrol reconfigure
fi
if ! running /run/slurmd.pid; then
  slurmd -N localhost
fi

# Ready when the node is idle (or mixed/allocated: jobs of an earlier run).
for _ in $(seq 100); do
  state="$(sinfo -h -n localhost -o %T 2> /dev/null || true)"
  case "$state" in
    idle*|mixed*|allocated*|completing*) echo "slurm start: localhost $state"; exit 0 ;;
    drain*|down*) scontrol update NodeName=localhost State=RESUME > /dev/null 2>&1 || true ;;
  esac
  sleep 0.2
done
echo "slurm start: node not ready (state '${state:-none}'); see /var/log/slurm/slurmd.log" >&2
exit 1
