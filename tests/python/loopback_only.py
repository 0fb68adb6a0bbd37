"""Refuse to open a DDS participant outside a loopback-only network namespace, as the
Rust side's `knee_sim::node::netns::ensure_loopback_only` does: the interfaces are read
from /proc/self/net/dev (the calling process's namespace; /sys/class/net shows the
namespace of whoever mounted sysfs). Imported first by every peer script that opens a
participant; exits with status 2 and says why when another interface is present."""

import sys


def interfaces():
    with open("/proc/self/net/dev") as f:
        lines = f.read().splitlines()[2:]
    return [l.split(":", 1)[0].strip() for l in lines if ":" in l]


def require():
    try:
        others = [n for n in interfaces() if n != "lo"]
    except OSError as e:
        sys.exit(f"refusing to open a DDS participant: cannot list the interfaces: {e}")
    if others:
        print(
            f"refusing to open a DDS participant: network interfaces other than loopback "
            f"are present ({', '.join(others)}); run inside launch_scripts/netns.sh",
            file=sys.stderr,
        )
        sys.exit(2)


require()
