"""Comparison of decoded ROS 2 messages with the values the Rust recorder wrote.

The expected values are the serde JSON of each message (field names as in the .msg).
Floats must be equal exactly, or, for float32 fields, equal to the expected value
rounded to float32. uint8[] fields (bytes, numpy arrays) compare as lists of ints.
"""

import dataclasses
import json
import struct


def load_expected(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def field_names(obj):
    """Field names of a decoded message object (mcap_ros2 or rosbags), constants excluded."""
    if dataclasses.is_dataclass(obj):
        names = [f.name for f in dataclasses.fields(obj)]
    else:
        names = list(getattr(type(obj), "__slots__", ()))
    return [n for n in names if not n.startswith("__") and not n.isupper()]


def as_f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def compare(got, want, path="msg", problems=None):
    """Append a description of every difference between `got` and `want` to `problems`."""
    if problems is None:
        problems = []
    if isinstance(want, dict):
        names = field_names(got)
        if set(names) != set(want):
            problems.append(f"{path}: fields {sorted(names)} != expected {sorted(want)}")
        for k, v in want.items():
            if not hasattr(got, k):
                problems.append(f"{path}.{k}: missing")
                continue
            compare(getattr(got, k), v, f"{path}.{k}", problems)
    elif isinstance(want, list):
        if isinstance(got, (bytes, bytearray, memoryview)):
            got = list(bytes(got))
        elif hasattr(got, "tolist"):
            got = got.tolist()
        if len(got) != len(want):
            problems.append(f"{path}: {len(got)} elements, expected {len(want)}")
            return problems
        for i, (g, w) in enumerate(zip(got, want)):
            compare(g, w, f"{path}[{i}]", problems)
    elif isinstance(want, bool):
        if got is not want and not (hasattr(got, "item") and got.item() is want):
            problems.append(f"{path}: {got!r} != {want!r}")
    elif isinstance(want, (int, float)):
        g = got.item() if hasattr(got, "item") else got
        if isinstance(g, bool) or not isinstance(g, (int, float)):
            problems.append(f"{path}: {g!r} is not a number (expected {want!r})")
        elif not (g == want or (isinstance(g, float) and g == as_f32(float(want)))):
            problems.append(f"{path}: {g!r} != {want!r}")
    elif isinstance(want, str):
        if got != want:
            problems.append(f"{path}: {got!r} != {want!r}")
    else:
        problems.append(f"{path}: unexpected expected value {want!r}")
    return problems


def report(problems, what):
    if problems:
        for p in problems[:50]:
            print("MISMATCH", p)
        raise SystemExit(f"{what}: {len(problems)} mismatches")
