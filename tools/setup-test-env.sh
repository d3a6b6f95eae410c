#!/usr/bin/env bash
# Prepares this machine for the tests: whatever the tests need beyond packages (loopback
# addresses for the fake GigE Vision cameras, ...). Idempotent; run as root (CI is root).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
for step in "$here"/ci/setup-*.sh; do
  [[ -e "$step" ]] || continue
  echo "setup-test-env: $(basename "$step")"
  bash "$step"
done
