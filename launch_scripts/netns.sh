#!/usr/bin/env bash
# Run a command inside a private network namespace that has only loopback (with
# multicast routed to lo), so DDS discovery can never reach a real interface.
#   launch_scripts/netns.sh CMD [ARGS...]
# As root this uses `unshare -n`; as another user `unshare -rn` (user namespace).
set -euo pipefail
if [ $# -eq 0 ]; then
  echo "usage: $0 CMD [ARGS...]  (runs CMD in a loopback-only network namespace)" >&2
  exit 2
fi
if [ "$(id -u)" -eq 0 ]; then flags=-n; else flags=-rn; fi
exec unshare $flags sh -c 'ip link set lo up && ip link set lo multicast on &&
  ip route add 224.0.0.0/4 dev lo && exec "$@"' netns "$@"
