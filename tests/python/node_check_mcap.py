"""Independent check of a node recording: reads OUT.mcap with the `mcap` and
`mcap-ros2-support` packages (decoding from the embedded ros2msg schemas) and prints
JSON: per topic the count, the schema name, the first frame_id, and a few values.

    node_check_mcap.py OUT.mcap
"""
import json
import sys

from ruamel.yaml import YAML  # installed with rosbags; reads the QoS metadata
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

out = {}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    header = reader.get_header()
    out["_profile"] = header.profile
    for schema, channel, message, ros in reader.iter_decoded_messages():
        t = out.setdefault(channel.topic, {
            "count": 0, "schema": schema.name, "encoding": schema.encoding,
            "message_encoding": channel.message_encoding,
            "qos": YAML(typ="safe").load(channel.metadata.get("offered_qos_profiles", "[]")),
        })
        t["count"] += 1
        if hasattr(ros, "header"):
            t.setdefault("frame_id", ros.header.frame_id)
            t["last_stamp"] = ros.header.stamp.sec + ros.header.stamp.nanosec * 1e-9
        if channel.topic == "/knee/femur_pose":
            t["last_y"] = ros.pose.position.y
        if channel.topic == "/knee/flexion_angle":
            t.setdefault("first_data", ros.data)
        if channel.topic == "/knee/contact_pressure":
            t["fields"] = [fl.name for fl in ros.fields]
print(json.dumps(out))
