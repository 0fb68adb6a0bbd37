"""The rclpy side of `cargo bench --bench node_latency -- rclpy`: real rclpy on
rmw_fastrtps_cpp publishes flexion and load at 100 Hz (stamped with the wall clock at
sending) and subscribes to every output whose type has an rclpy wheel: pose, twist,
/tf, the pressure cloud, friction, diagnostics, the surfaces and the wear map.

    rclpy_latency_peer.py SECONDS [--pose-only]

With --pose-only it subscribes to the pose alone (a light client, for comparison).

Prints JSON: for each input after the first second, the latency from sending it to the
first pose stamped after the previous input's stamp ("computed with it", as the Rust
peer of the bench measures), p50 and p99 in ms; the messages received per topic; the
pose rate. Runs only inside a loopback-only network namespace.
"""

import json
import math
import sys
import time

sys.path.insert(0, __file__.rsplit("/", 2)[0] + "/tests/python")
import loopback_only  # noqa: E402,F401  (refuses outside a loopback-only namespace)
import rclpy  # noqa: E402
from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,  # noqa: E402
                       qos_profile_sensor_data)

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

seconds = float(sys.argv[1])
pose_only = "--pose-only" in sys.argv[2:]
rclpy.init()
node = rclpy.create_node("latency_peer")
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
w_flex = node.create_publisher(Float64, "/knee/flexion_angle", 10)
w_load = node.create_publisher(WrenchStamped, "/knee/femur_load", 10)
counts = {}
poses = []  # (stamp ns, arrival ns)


def count(key):
    counts[key] = 0

    def cb(_m):
        counts[key] += 1
    return cb


def on_pose(m):
    poses.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, time.time_ns()))


node.create_subscription(PoseStamped, "/knee/femur_pose", on_pose, 100)
if not pose_only:
    node.create_subscription(TwistStamped, "/knee/femur_twist", count("twist"), 100)
    node.create_subscription(PointCloud2, "/knee/contact_pressure", count("pressure"),
                             qos_profile_sensor_data)
    node.create_subscription(WrenchStamped, "/knee/friction", count("friction"), 100)
    node.create_subscription(DiagnosticArray, "/diagnostics", count("diagnostics"), 10)
    node.create_subscription(MarkerArray, "/knee/surfaces", count("surfaces"), latched)
    node.create_subscription(PointCloud2, "/knee/wear_map", count("wear_map"), latched)
    try:
        from tf2_msgs.msg import TFMessage  # not among the wheels found; counted if present
        node.create_subscription(TFMessage, "/tf", count("tf"), 100)
    except ImportError:
        pass

# discovery first
t_end = time.time() + 1.0
while time.time() < t_end:
    rclpy.spin_once(node, timeout_sec=0.01)

sent = []  # (stamp ns, send ns)
t0 = time.time()
nxt = t0
while time.time() - t0 < seconds:
    now = time.time()
    if now >= nxt:
        ns = time.time_ns()
        s = now - t0
        w_flex.publish(Float64(data=0.35 + 0.3 * math.sin(2 * math.pi * s / 1.1)))
        w = WrenchStamped()
        w.header.stamp.sec, w.header.stamp.nanosec = ns // 10**9, ns % 10**9
        w.header.frame_id = "tibia"
        w.wrench.force.y = -(1200.0 + 800.0 * math.sin(2 * math.pi * s / 1.1) ** 2)
        w_load.publish(w)
        sent.append((ns, time.time_ns()))
        nxt += 0.01
    rclpy.spin_once(node, timeout_sec=0.0005)

lat = []
j = 0
for (prev, _), (_, at) in zip(sent[100:], sent[101:]):
    while j < len(poses) and poses[j][0] <= prev:
        j += 1
    if j < len(poses):
        lat.append((poses[j][1] - at) / 1e6)
lat.sort()


def pct(p):
    return lat[round((len(lat) - 1) * p)] if lat else None


span = (poses[-1][1] - poses[0][1]) / 1e9 if len(poses) > 1 else 0.0
out = {"samples": len(lat), "p50_ms": pct(0.5), "p99_ms": pct(0.99),
       "pose_rate_hz": (len(poses) - 1) / span if span else 0.0, "poses": len(poses),
       "counts": counts}
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
