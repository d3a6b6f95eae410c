#!/bin/sh
# Adds the loopback addresses 127.0.0.2 .. 127.0.0.9 (one /32 each on lo) on which the drivers
# tests run Aravis fake GigE Vision cameras, one camera per address (a GigE Vision device owns
# UDP port 3956 on its address). Idempotent: addresses already present are left alone.
# Needs root (CAP_NET_ADMIN). Usage: sudo tools/ci/setup-loopback.sh
set -eu

if ! command -v ip >/dev/null 2>&1; then
  echo "setup-loopback.sh: the 'ip' command (iproute2) is missing; install iproute2" >&2
  exit 1
fi

for n in 2 3 4 5 6 7 8 9; do
  address="127.0.0.$n"
  if ip -4 addr show dev lo | grep -q "inet $address/"; then
    continue
  fi
  ip addr add "$address/32" dev lo
done
ip -4 addr show dev lo | grep -c "inet 127\.0\.0\.[2-9]/32" | \
  xargs -I{} echo "setup-loopback.sh: {} fake-camera addresses on lo (127.0.0.2-127.0.0.9)"
