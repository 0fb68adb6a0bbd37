"""Decode the wear attachments of two runs of the same case, one recorded with
record.wear_encoding quantized and one exact, with launch_scripts/read_wear.py (written
from the format's documentation, not from knee_sim's reader), and print JSON: per
column the largest |quantized - exact| over the grid divided by the column's largest
|exact| value, the column sums of both, and the number of contact nodes.

usage: check_wear.py QUANTIZED.mcap EXACT.mcap
"""

import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "launch_scripts"))
import read_wear  # noqa: E402

_, q = read_wear.read(sys.argv[1])
_, e = read_wear.read(sys.argv[2])
assert len(q) == len(e) == 1, (len(q), len(e))
q, e = q[0], e[0]
assert q["encoding"] == "quantized" and e["encoding"] == "exact"
out = {"error_over_max": {}, "sums_quantized": {}, "sums_exact": {},
       "contact_nodes": int(np.count_nonzero(e["contact_time_s"]))}
for c in read_wear.COLUMNS:
    m = float(np.abs(e[c]).max())
    err = float(np.abs(q[c] - e[c]).max())
    out["error_over_max"][c] = err / m if m > 0 else err
    out["sums_quantized"][c] = float(np.sum(q[c]))
    out["sums_exact"][c] = float(np.sum(e[c]))
print(json.dumps(out))
