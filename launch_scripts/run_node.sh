#!/usr/bin/env bash
# Run the knee_sim ROS 2 node inside a private, loopback-only network namespace, so its
# DDS traffic can never reach a real interface. Arguments go to `knee_sim node`.
#   launch_scripts/run_node.sh --gait bags/walking.mcap --record out.mcap --duration 10
#   launch_scripts/run_node.sh --ros-args -p publish_rate:=100 --
# Builds the release binary first when run from a checkout with cargo; KNEE_SIM=/path overrides
# (else target/release/knee_sim, target/debug/knee_sim, knee_sim on PATH).
# Peers (rviz, ros2 topic echo, a musculoskeletal model) must run in the same namespace:
#   launch_scripts/netns.sh sh -c 'launch_scripts/run_node.sh ... & my_peer'
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${KNEE_SIM:-}"
# In a checkout, build (a no-op when up to date) so the node is never stale.
if [ -z "$bin" ] && command -v cargo >/dev/null 2>&1 && [ -f "$root/Cargo.toml" ]; then
  (cd "$root" && cargo build --release --quiet)
  bin="${CARGO_TARGET_DIR:-$root/target}/release/knee_sim"
fi
if [ -z "$bin" ]; then
  for c in "${CARGO_TARGET_DIR:-$root/target}/release/knee_sim" "${CARGO_TARGET_DIR:-$root/target}/debug/knee_sim"; do
    if [ -x "$c" ]; then bin="$c"; break; fi
  done
fi
bin="${bin:-knee_sim}"
# Already loopback-only (e.g. started from netns.sh)? Then run directly.
if [ "$(tail -n +3 /proc/self/net/dev | cut -d: -f1 | tr -d ' ' | grep -vx lo | wc -l)" -eq 0 ]; then
  exec "$bin" node "$@"
fi
exec "$root/launch_scripts/netns.sh" "$bin" node "$@"
