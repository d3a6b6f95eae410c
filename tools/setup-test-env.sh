#!/usr/bin/env bash
# Prepares this machine for the tests: whatever the tests need beyond packages (loopback
# addresses for the fake GigE Vision cameras, the single-node Slurm of the batch test, ...).
# Idempotent; run as root (CI is root).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
for step in "$here"/ci/setup-*.sh; do
  [[ -e "$step" ]] || continue
  echo "setup-test-env: $(basename "$step")"
  bash "$step"
done
# munge, slurmctld and slurmd on localhost (docs/batch.md); kept when already running.
echo "setup-test-env: slurm/start.sh"
# Not fatal: only the tests labelled slurm need it, and they fail with a message saying how to
# start it (a machine without Slurm must still run every other test).
bash "$here/ci/slurm/start.sh" || echo "setup-test-env: Slurm did not start; the slurm tests will fail"
