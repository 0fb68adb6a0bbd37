"""Decode every message of a `knee_sim simulate --out` recording with two independent
readers (mcap + mcap-ros2-support, and rosbags) and print, as JSON, what each saw:
message counts per topic, the largest medial/lateral contact force magnitude on
/knee/contact, and the last femur pose."""
import json
import math
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

path = Path(sys.argv[1])


def norm(v):
    return math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)


def summarise(messages):
    counts, peak, last_pose = {}, [0.0, 0.0], None
    for topic, msg in messages:
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/knee/contact":
            peak[0] = max(peak[0], norm(msg.medial.force))
            peak[1] = max(peak[1], norm(msg.lateral.force))
        if topic == "/knee/femur_pose":
            p = msg.pose.position
            last_pose = [p.x, p.y, p.z]
    return {"counts": counts, "peak_force": peak, "last_pose": last_pose}


with open(path, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    a = summarise((ch.topic, m) for _, ch, _, m in reader.iter_decoded_messages())

with AnyReader([path]) as r:
    b = summarise(
        (c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages(connections=r.connections)
    )

print(json.dumps({"mcap": a, "rosbags": b}))
