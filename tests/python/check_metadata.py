"""Print a file's metadata records and its message count, read with the Python `mcap`
reader (CRCs checked, every message decoded with `mcap-ros2-support`), as JSON:
`{"metadata": [[name, {key: value}], ...], "messages": N}`.

usage: check_metadata.py FILE.mcap
"""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
    metadata = [[m.name, dict(m.metadata)] for m in reader.iter_metadata()]
    n = sum(1 for _ in reader.iter_decoded_messages())
print(json.dumps({"metadata": metadata, "messages": n}))
