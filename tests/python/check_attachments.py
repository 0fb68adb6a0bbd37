"""List the attachments of an MCAP file with the Python `mcap` reader, twice: through the
summary's attachment index (SeekingReader) and by reading every record in order
(NonSeekingReader, chunk and data-section CRCs checked), and count the messages.
Prints JSON: {"indexed": [...], "linear": [...], "messages": N}, one entry per
attachment: [name, media_type, log_time, create_time, size, sha256 of the data].
"indexed" is null for a file without a summary.

usage: check_attachments.py FILE.mcap
"""

import hashlib
import json
import sys

from mcap.reader import NonSeekingReader, SeekingReader


def entry(a):
    return [a.name, a.media_type, a.log_time, a.create_time, len(a.data),
            hashlib.sha256(a.data).hexdigest()]


path = sys.argv[1]
with open(path, "rb") as f:
    reader = SeekingReader(f)
    indexed = None
    if reader.get_summary() is not None:
        indexed = [entry(a) for a in reader.iter_attachments()]
with open(path, "rb") as f:
    linear = [entry(a) for a in NonSeekingReader(f, validate_crcs=True).iter_attachments()]
with open(path, "rb") as f:
    messages = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
print(json.dumps({"indexed": indexed, "linear": linear, "messages": messages}))
