#!/usr/bin/env python3
"""Drive a running knee_sim node from rclpy and watch the femur move.

Publishes a walking-like flexion (0.3 + 0.2·sin(πt) rad) and an 800 N axial load at
100 Hz, prints the femur pose and the contact-pressure cloud once a second, and halfway
through raises the friction coefficient through the node's parameter service.

    launch_scripts/netns.sh sh -c 'launch_scripts/run_node.sh & sleep 3;
        .venv-ros/bin/python launch_scripts/rclpy_drive.py --seconds 10; kill %1'

(Both in one loopback-only namespace, as every DDS peer here.) The script checks that
before it opens a participant and refuses otherwise; on a machine where DDS may use the
network, pass --allow-network.

`.venv-ros` comes from launch_scripts/setup_ros_venv.sh (rclpy on rmw_fastrtps_cpp from
the PyPI wheels); a sourced ROS 2 install works the same. Use the node's ROS_DOMAIN_ID.

Unless FASTDDS_DEFAULT_PROFILES_FILE is already set, it uses
launch_scripts/fastdds_client_profile.xml (a 0.1 s writer heartbeat), with which a
fresh process's first parameter call is answered within a second even when its first
request is dropped by the node's DDS stack (see that file).
"""

import argparse
import math
import os
import time

# before rclpy loads Fast DDS
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE",
                      os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                   "fastdds_client_profile.xml"))

import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402


def other_interfaces():
    """The network interfaces of this process's namespace other than lo
    (/proc/self/net/dev shows the calling process's namespace)."""
    with open("/proc/self/net/dev") as f:
        names = [l.split(":", 1)[0].strip() for l in f.read().splitlines()[2:] if ":" in l]
    return [n for n in names if n != "lo"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="how long to drive")
    ap.add_argument("--node", default="knee_sim", help="the node's name (for parameters)")
    ap.add_argument("--allow-network", action="store_true",
                    help="open the DDS participant even where interfaces other than lo exist")
    a = ap.parse_args()
    others = other_interfaces()
    if others and not a.allow_network:
        raise SystemExit(
            f"refusing to open a DDS participant: interfaces other than loopback are present "
            f"({', '.join(others)}); run inside launch_scripts/netns.sh, or pass --allow-network")

    rclpy.init()
    node = rclpy.create_node("knee_sim_driver")
    flex = node.create_publisher(Float64, "/knee/flexion_angle", 10)
    load = node.create_publisher(WrenchStamped, "/knee/femur_load", 10)
    last = {}
    node.create_subscription(PoseStamped, "/knee/femur_pose",
                             lambda m: last.__setitem__("pose", m), 10)
    node.create_subscription(PointCloud2, "/knee/contact_pressure",
                             lambda m: last.__setitem__("cloud", m), qos_profile_sensor_data)
    params = AsyncParameterClient(node, a.node)

    t0 = time.time()
    nxt, shown, raised = t0, t0, False
    while time.time() - t0 < a.seconds:
        now = time.time()
        if now >= nxt:
            flex.publish(Float64(data=0.3 + 0.2 * math.sin(math.pi * (now - t0))))
            w = WrenchStamped()
            w.header.stamp = node.get_clock().now().to_msg()
            w.header.frame_id = "tibia"       # loads are in the tibia frame, N and N·m
            w.wrench.force.y = -800.0         # axial compression
            load.publish(w)
            nxt += 0.01
        if now - shown >= 1.0 and "pose" in last:
            p = last["pose"].pose.position
            n = last["cloud"].width if "cloud" in last else 0
            print(f"t = {now - t0:5.1f} s  femur origin ({p.x * 1e3:6.2f}, {p.y * 1e3:6.2f}, "
                  f"{p.z * 1e3:6.2f}) mm  {n} nodes in contact")
            shown = now
        if not raised and now - t0 > a.seconds / 2 and params.services_are_ready():
            params.set_parameters([Parameter("friction.mu_c", value=0.1)])
            print("friction.mu_c := 0.1 requested")
            raised = True
        rclpy.spin_once(node, timeout_sec=0.002)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
