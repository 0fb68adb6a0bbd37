"""Decode every message of an MCAP file with the Python `mcap` + `mcap-ros2-support`
readers (from the schemas embedded in the file) and compare with the expected values.

usage: check_mcap_ros2.py FILE.mcap EXPECTED.json
"""

import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from compare import compare, load_expected, report


def main(path, expected_path):
    expected = load_expected(expected_path)
    problems = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        header = reader.get_header()
        if header.profile != "ros2":
            problems.append(f"header profile {header.profile!r} != 'ros2'")
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise SystemExit("no summary/statistics")
        if summary.statistics.message_count != len(expected):
            problems.append(
                f"statistics: {summary.statistics.message_count} messages != {len(expected)}"
            )
        for schema in summary.schemas.values():
            if schema.encoding != "ros2msg":
                problems.append(f"schema {schema.name}: encoding {schema.encoding!r}")
        for ch in summary.channels.values():
            if ch.message_encoding != "cdr":
                problems.append(f"channel {ch.topic}: encoding {ch.message_encoding!r}")
            if "offered_qos_profiles" not in ch.metadata:
                problems.append(f"channel {ch.topic}: no offered_qos_profiles")
        n = 0
        for (schema, channel, message, decoded), want in zip(
            reader.iter_decoded_messages(log_time_order=False), expected
        ):
            n += 1
            where = f"#{n} {channel.topic}"
            if channel.topic != want["topic"] or schema.name != want["type"]:
                problems.append(f"{where}: {channel.topic} {schema.name} != {want['topic']} {want['type']}")
                continue
            if message.log_time != want["log_time"] or message.publish_time != want["publish_time"]:
                problems.append(f"{where}: times {message.log_time} {message.publish_time}")
            if message.data.hex() != want["cdr_hex"]:
                problems.append(f"{where}: raw CDR differs")
            compare(decoded, want["value"], where, problems)
        if n != len(expected):
            problems.append(f"read {n} messages, expected {len(expected)}")
    report(problems, "mcap_ros2")
    types = sorted({w["type"] for w in expected})
    print(f"mcap_ros2: {n} messages of {len(types)} types decoded and equal")


if __name__ == "__main__":
    main(*sys.argv[1:])
