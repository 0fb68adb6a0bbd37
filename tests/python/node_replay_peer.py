"""Cyclone DDS subscriber for the replay test: listens for SECONDS to
rt/knee/femur_pose (PoseStamped), rt/custom/renamed (a type unknown to knee_sim,
foo_msgs/msg/Bar {uint32 n; string s}) and rt/clock (rosgraph_msgs/Clock), and prints
JSON with arrival times and values. With POSES and BARS it stops early, half a second
after it has that many of each (so a late clock message still comes in).

    node_replay_peer.py DOMAIN_ID SECONDS [POSES BARS]
"""
import json
import sys
import time
from dataclasses import dataclass

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
import cyclonedds.idl.types as t
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from node_types import Clock, PoseStamped, stamp_s


@dataclass
class Bar(IdlStruct, typename="foo_msgs::msg::dds_::Bar_"):
    n: t.uint32 = 0
    s: str = ""


rel = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(100))
best = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(10))
dp = DomainParticipant(int(sys.argv[1]))
readers = {
    "pose": DataReader(dp, Topic(dp, "rt/knee/femur_pose", PoseStamped), qos=rel),
    "bar": DataReader(dp, Topic(dp, "rt/custom/renamed", Bar), qos=rel),
    "clock": DataReader(dp, Topic(dp, "rt/clock", Clock), qos=rel),
}
got = {k: [] for k in readers}
print("ready", flush=True)
end = time.time() + float(sys.argv[2])
want = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) > 4 else None
while time.time() < end:
    if want and len(got["pose"]) >= want[0] and len(got["bar"]) >= want[1]:
        end = min(end, time.time() + 0.5)
        want = None
    now = time.time()
    for k, r in readers.items():
        for s in r.take(N=200):
            if type(s).__name__ == "InvalidSample":  # writer gone (end of replay)
                continue
            if k == "pose":
                got[k].append([now, stamp_s(s.header), s.header.frame_id, s.pose.position.x])
            elif k == "bar":
                got[k].append([now, s.n, s.s])
            else:
                got[k].append([now, s.clock.sec + s.clock.nanosec * 1e-9])
    time.sleep(0.001)
print(json.dumps(got))
