"""Write a rosbag2 folder with rosbags' own writer (version 9, MCAP storage), as users
with rosbags 0.11 do: a gait of 2 s at 100 Hz, /knee/flexion_angle (std_msgs/Float64, rad)
and /knee/femur_load (geometry_msgs/WrenchStamped, N), from a sine profile.

    python write_rosbags_v9.py OUT_DIR
"""
import math
import sys

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

out = sys.argv[1]
ts = get_typestore(Stores.ROS2_HUMBLE)
F64 = ts.types["std_msgs/msg/Float64"]
Wrench = ts.types["geometry_msgs/msg/WrenchStamped"]
W = ts.types["geometry_msgs/msg/Wrench"]
V3 = ts.types["geometry_msgs/msg/Vector3"]
Header = ts.types["std_msgs/msg/Header"]
Time = ts.types["builtin_interfaces/msg/Time"]

with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
    cf = w.add_connection("/knee/flexion_angle", F64.__msgtype__, typestore=ts)
    cl = w.add_connection("/knee/femur_load", Wrench.__msgtype__, typestore=ts)
    for i in range(200):
        t = i * 10_000_000
        phase = i / 100.0
        flex = 0.35 + 0.3 * math.sin(2 * math.pi * phase)
        w.write(cf, t, ts.serialize_cdr(F64(data=flex), F64.__msgtype__))
        stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        load = Wrench(
            header=Header(stamp=stamp, frame_id="tibia"),
            wrench=W(
                force=V3(x=0.0, y=-800.0 - 400.0 * math.sin(2 * math.pi * phase), z=0.0),
                torque=V3(x=0.0, y=0.0, z=0.0),
            ),
        )
        w.write(cl, t, ts.serialize_cdr(load, Wrench.__msgtype__))
print("wrote 400 messages")
