"""Real ROS 2 in the loop, sim time and names: an rclpy node on rmw_fastrtps_cpp is the
time source of a knee_sim node started with use_sim_time:=true, a namespace and a
remapped load topic, drives it and reads it.

    rclpy_sim_peer.py SECONDS NAMESPACE LOAD_TOPIC

It publishes /clock (rosgraph_msgs/Clock) from 1000 s on at real-time rate, flexion on
NAMESPACE/knee/flexion_angle and loads (stamped with that clock) on LOAD_TOPIC, 100 Hz,
and checks: the node appears as NAMESPACE/knee_sim; it subscribes LOAD_TOPIC and not the
unremapped name, and /clock as rosgraph_msgs/msg/Clock only; its poses on
NAMESPACE/knee/femur_pose are stamped in the sim time that was published (not wall
time) and follow the flexion at their stamp; its use_sim_time parameter reads true
through rclpy's parameter client at NAMESPACE/knee_sim. Prints JSON; every failed
check is listed in "failures" (exit status 1). Runs only inside a loopback-only
network namespace (loopback_only.py).
"""

import json
import math
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
import rclpy
from rclpy.parameter_client import AsyncParameterClient

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

seconds, ns, load_topic = float(sys.argv[1]), sys.argv[2].rstrip("/"), sys.argv[3]
T0 = 1000.0
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def flexion(t):
    return 0.3 + 0.2 * math.sin(math.pi * t)


rclpy.init()
node = rclpy.create_node("sim_peer")
w_clock = node.create_publisher(Clock, "/clock", 10)
w_flex = node.create_publisher(Float64, f"{ns}/knee/flexion_angle", 10)
w_load = node.create_publisher(WrenchStamped, load_topic, 10)
poses = []
node.create_subscription(PoseStamped, f"{ns}/knee/femur_pose",
                         lambda m: poses.append((time.time(), m)), 100)

t0 = time.time()
nxt = t0
last_sim = T0
while time.time() - t0 < seconds:
    now = time.time()
    if now >= nxt:
        last_sim = T0 + (now - t0)
        sec = int(last_sim)
        st = Time(sec=sec, nanosec=int((last_sim - sec) * 1e9))
        w_clock.publish(Clock(clock=st))
        w_flex.publish(Float64(data=flexion(last_sim - T0)))
        load = WrenchStamped()
        load.header.stamp = st
        load.header.frame_id = "tibia"
        load.wrench.force.y = -800.0
        w_load.publish(load)
        nxt = max(nxt + 0.01, now + 0.005)
    rclpy.spin_once(node, timeout_sec=0.002)

out = {"poses": len(poses)}
names = node.get_node_names_and_namespaces()
check(("knee_sim", ns) in names, f"node {ns}/knee_sim not in the graph: {names}")


def subscribers(topic):
    return [(i.node_namespace, i.node_name, i.topic_type)
            for i in node.get_subscriptions_info_by_topic(topic)]


out["load_subscribers"] = subscribers(load_topic)
check((ns, "knee_sim", "geometry_msgs/msg/WrenchStamped") in out["load_subscribers"],
      f"knee_sim does not subscribe the remapped {load_topic}: {out['load_subscribers']}")
unmapped = [s for s in subscribers(f"{ns}/knee/femur_load") if s[1] == "knee_sim"]
check(not unmapped, f"knee_sim still subscribes {ns}/knee/femur_load: {unmapped}")
out["clock_subscribers"] = [s for s in subscribers("/clock") if s[1] == "knee_sim"]
check(out["clock_subscribers"] == [(ns, "knee_sim", "rosgraph_msgs/msg/Clock")],
      f"/clock subscriptions of knee_sim: {out['clock_subscribers']}")

late = [(w, m) for (w, m) in poses if w > t0 + 3.0]
if check(len(late) > 20, f"poses after 3 s: {len(late)}"):
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in late]
    out["stamp_range_s"] = [min(stamps), max(stamps)]
    check(T0 <= min(stamps) and max(stamps) <= last_sim + 0.5,
          f"pose stamps {min(stamps):.3f}..{max(stamps):.3f} s outside the published clock "
          f"{T0}..{last_sim:.3f} s")
    errs = []
    for _, m in late[::10]:
        q = m.pose.orientation
        ts = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        errs.append(abs(2.0 * math.atan2(q.z, q.w) - flexion(ts - T0)))
    out["flexion_error_rad_max"] = max(errs)
    check(max(errs) < 0.05, f"pose flexion against the flexion at its sim stamp: {max(errs):.4f} rad")
    # the newest pose is recent on the sim clock: the node follows /clock, not wall time
    check(last_sim - max(stamps) < 1.0, f"newest pose {last_sim - max(stamps):.3f} s behind /clock")

client = AsyncParameterClient(node, f"{ns}/knee_sim")
if check(client.wait_for_services(timeout_sec=10.0), f"parameter services of {ns}/knee_sim not found"):
    fut = client.get_parameters(["use_sim_time"])
    t = time.time()
    while not fut.done() and time.time() - t < 5.0:
        rclpy.spin_once(node, timeout_sec=0.01)
    if check(fut.done(), "get use_sim_time: no reply within 5 s"):
        check(fut.result().values[0].bool_value, f"use_sim_time {fut.result().values[0]}")

out["failures"] = failures
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
sys.exit(1 if failures else 0)
