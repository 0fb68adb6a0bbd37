"""Check a recording of /knee/flexion_angle (std_msgs/msg/Float64, data = 0, 1, 2, ...)
with both independent readers: exactly N messages, values 0..N-1 in order.
With --unreadable instead: both readers must fail on the (damaged) file.

usage: check_sequence.py FILE.mcap N
       check_sequence.py FILE.mcap --unreadable
"""

import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader


def with_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        return [d.data for _, ch, _, d in reader.iter_decoded_messages()
                if ch.topic == "/knee/flexion_angle"]


def with_rosbags(path):
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if c.topic == "/knee/flexion_angle"]
        return [reader.deserialize(raw, c.msgtype).data
                for c, _, raw in reader.messages(connections=conns)]


def main(path, n):
    if n == "--unreadable":
        for name, read in (("mcap", with_mcap), ("rosbags", with_rosbags)):
            try:
                values = read(path)
            except Exception as e:  # noqa: BLE001 - any failure is what we expect
                print(f"{name}: fails as expected: {type(e).__name__}: {e}")
            else:
                raise SystemExit(f"{name} read {len(values)} messages of a damaged file")
        return
    n = int(n)
    for name, read in (("mcap", with_mcap), ("rosbags", with_rosbags)):
        values = read(path)
        if values != [float(i) for i in range(n)]:
            raise SystemExit(f"{name}: {len(values)} values, expected 0..{n - 1}: {values[:5]}...")
        print(f"{name}: {n} messages, values 0..{n - 1} in order")


if __name__ == "__main__":
    main(*sys.argv[1:])
