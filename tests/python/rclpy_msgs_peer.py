"""rclpy with the colcon-built knee_sim_msgs (launch_scripts/build_msgs.sh): subscribes to
/knee/contact (knee_sim_msgs/msg/ContactState), /knee/wear (WearState) and /tf
(tf2_msgs/msg/TFMessage, generated there too: no wheel of it exists) with the generated
Python types, and /knee/wear_map (sensor_msgs/PointCloud2, transient-local), for SECONDS
and on until a wear state and a wear map have come (at most MAX_SECONDS), and
prints every message received as JSON on stdout (the Rust test compares them with the
node's own recording).

    python rclpy_msgs_peer.py SECONDS MAX_SECONDS
"""
import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from knee_sim_msgs.msg import ContactState, WearState
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage


def vec(v):
    return [v.x, v.y, v.z]


def condyle(c):
    return {
        "force": vec(c.force),
        "moment": vec(c.moment),
        "area": c.area,
        "max_pressure": c.max_pressure,
        "centre_of_pressure": vec(c.centre_of_pressure),
        "node_count": c.node_count,
    }


def estimate(e):
    return {
        "max_linear_wear_medial": e.max_linear_wear_medial,
        "max_linear_wear_lateral": e.max_linear_wear_lateral,
        "volumetric_wear": e.volumetric_wear,
        "max_creep": e.max_creep,
    }


def header(h):
    return {"stamp": [h.stamp.sec, h.stamp.nanosec], "frame_id": h.frame_id}


def main():
    seconds = float(sys.argv[1])
    longest = float(sys.argv[2])
    rclpy.init()
    node = Node("knee_msgs_peer")
    qos = QoSProfile(
        depth=100,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    out = {"contact": [], "wear": [], "tf": [], "wear_map": [], "types": []}

    def on_contact(m):
        out["contact"].append(
            {"header": header(m.header), "medial": condyle(m.medial), "lateral": condyle(m.lateral)}
        )

    def on_wear(m):
        out["wear"].append(
            {
                "header": header(m.header),
                "cycles": m.cycles,
                "method_i": estimate(m.method_i),
                "method_ii": estimate(m.method_ii),
                "method_iii": estimate(m.method_iii),
            }
        )

    def on_tf(m):
        for t in m.transforms:
            r = t.transform.rotation
            out["tf"].append(
                {
                    "header": header(t.header),
                    "child_frame_id": t.child_frame_id,
                    "translation": vec(t.transform.translation),
                    "rotation": [r.x, r.y, r.z, r.w],
                }
            )

    def on_wear_map(m):
        h = 0xCBF29CE484222325  # FNV-1a, 64 bit, over the point data
        for b in bytes(m.data):
            h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
        out["wear_map"].append(
            {
                "header": header(m.header),
                "width": m.width,
                "height": m.height,
                "point_step": m.point_step,
                "fields": [f.name for f in m.fields],
                "bytes": len(m.data),
                "fnv1a": h,
            }
        )

    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    node.create_subscription(PointCloud2, "/knee/wear_map", on_wear_map, latched)
    node.create_subscription(TFMessage, "/tf", on_tf, QoSProfile(depth=100))
    node.create_subscription(ContactState, "/knee/contact", on_contact, qos)
    node.create_subscription(WearState, "/knee/wear", on_wear, qos)
    start = time.monotonic()
    while True:
        waited = time.monotonic() - start
        if waited >= longest or (waited >= seconds and out["wear"] and out["wear_map"]):
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    out["types"] = sorted(
        {t for name, types in node.get_topic_names_and_types() if name in ("/knee/contact", "/knee/wear", "/tf") for t in types}
    )
    node.destroy_node()
    rclpy.shutdown()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
