"""A late-joining Cyclone DDS subscriber of the real knee_sim node's implant surfaces.

    node_surfaces_peer.py DOMAIN_ID TIMEOUT_S

Subscribes `rt/knee/surfaces` (visualization_msgs/MarkerArray, reliable,
transient-local, as RViz does) after the node is up, waits up to TIMEOUT_S for the
latched message and prints JSON: seconds until it arrived (null if it did not), and per
marker its namespace, frame, type and number of points. Runs only inside a
loopback-only network namespace (loopback_only.py).
"""

import json
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from node_types import MarkerArray

LATCHED = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
)

domain, timeout = int(sys.argv[1]), float(sys.argv[2])
dp = DomainParticipant(domain)
reader = DataReader(dp, Topic(dp, "rt/knee/surfaces", MarkerArray), qos=LATCHED)
t0 = time.time()
got = None
while time.time() - t0 < timeout and got is None:
    for s in reader.take(N=10):
        if type(s).__name__ != "InvalidSample":
            got = s
    time.sleep(0.02)
out = {"arrived_after_s": (time.time() - t0) if got is not None else None, "markers": []}
if got is not None:
    out["markers"] = [
        {"ns": m.ns, "frame": m.header.frame_id, "type": m.type, "points": len(m.points)}
        for m in got.markers
    ]
print(json.dumps(out))
