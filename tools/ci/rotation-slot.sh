#!/usr/bin/env bash
# Prints which of N rotating CI slots this commit takes (0..N-1): the number of commits of HEAD
# modulo N, so the CI runs of consecutive commits on a branch cycle through every slot and N
# runs cover them all. In a shallow clone (the count is the clone depth) it falls back to the
# commit hash (its first 7 hex digits modulo N: uniform, without the cycle guarantee); without
# git, slot 0. CI_ROTATION_SLOT=<k> overrides. Used by .ci/run and make ci-asan-shard.
set -euo pipefail
n="${1:?usage: rotation-slot.sh N}"
if [[ -n "${CI_ROTATION_SLOT:-}" ]]; then
  echo $((CI_ROTATION_SLOT % n))
elif ! git rev-parse HEAD > /dev/null 2>&1; then
  echo 0
elif [[ "$(git rev-parse --is-shallow-repository)" == true ]]; then
  echo $((16#$(git rev-parse --short=7 HEAD) % n))
else
  echo $(($(git rev-list --count HEAD) % n))
fi
