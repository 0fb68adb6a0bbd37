"""Read an MCAP file or rosbag2 folder with `rosbags` (typestore built from the schemas
embedded in the file), decode every message, compare with the expected values, and
re-encode each message with rosbags' own CDR serializer: the bytes must be identical to
what was recorded.

usage: check_rosbags.py FILE.mcap|BAG_DIR EXPECTED.json
"""

import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

from compare import compare, load_expected, report


def main(path, expected_path):
    expected = load_expected(expected_path)
    problems = []
    reencoded = 0
    with AnyReader([Path(path)]) as reader:
        if reader.message_count != len(expected):
            problems.append(f"message_count {reader.message_count} != {len(expected)}")
        for c in reader.connections:
            ext = c.ext
            if ext.serialization_format != "cdr":
                problems.append(f"{c.topic}: serialization {ext.serialization_format!r}")
            qos = ext.offered_qos_profiles
            # tf2_ros's broadcaster keeps 100 on /tf; every other topic the ROS default 10
            depth = 100 if c.topic.endswith("/tf") else 10
            if len(qos) != 1 or qos[0].depth != depth or qos[0].reliability.name != "RELIABLE" \
                    or qos[0].durability.name != "VOLATILE" or qos[0].history.name != "KEEP_LAST":
                problems.append(f"{c.topic}: offered_qos_profiles {qos!r}")
        n = 0
        for (conn, timestamp, raw), want in zip(reader.messages(), expected):
            n += 1
            where = f"#{n} {conn.topic}"
            if conn.topic != want["topic"] or conn.msgtype != want["type"]:
                problems.append(f"{where}: {conn.topic} {conn.msgtype} != {want['topic']} {want['type']}")
                continue
            if timestamp != want["log_time"]:
                problems.append(f"{where}: log time {timestamp} != {want['log_time']}")
            msg = reader.deserialize(raw, conn.msgtype)
            compare(msg, want["value"], where, problems)
            again = bytes(reader.typestore.serialize_cdr(msg, conn.msgtype, little_endian=True))
            if again != bytes(raw):
                problems.append(f"{where}: rosbags re-encodes {again.hex()} != {bytes(raw).hex()}")
            else:
                reencoded += 1
        if n != len(expected):
            problems.append(f"read {n} messages, expected {len(expected)}")
    report(problems, "rosbags")
    types = sorted({w["type"] for w in expected})
    print(f"rosbags: {n} messages of {len(types)} types decoded and equal; "
          f"{reencoded} re-encoded to identical bytes")


if __name__ == "__main__":
    main(*sys.argv[1:])
