"""Print the first value and the count of /knee/flexion_angle in a file, read with the
Python `mcap` reader (CRCs checked): `first F count N`.

usage: check_mcap_first.py FILE.mcap
"""

import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
    values = [d.data for _, ch, _, d in reader.iter_decoded_messages()
              if ch.topic == "/knee/flexion_angle"]
assert values == [values[0] + i for i in range(len(values))], "values are not consecutive"
print(f"first {int(values[0])} count {len(values)}")
