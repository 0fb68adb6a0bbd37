#!/usr/bin/env python3
"""Read the per-cycle wear data of a knee_sim recording without knee_sim.

A run recorded with `knee_sim simulate --out RUN.mcap` stores the tibial grid once
(attachment `knee_sim/wear/grid.bin`) and each completed gait cycle's per-node wear
accumulators (`knee_sim/wear/cycle_NNNNNN.bin`); older recordings hold one JSON object per
cycle (`cycle_NNNNNN.json`). This script decodes both from the format description alone
(the rustdoc of `knee_io::record::wear_store`, summarised in the README) and needs only
the PyPI packages `mcap`, `zstandard` and `numpy`.

    python3 launch_scripts/read_wear.py RUN.mcap                 # list the cycles
    python3 launch_scripts/read_wear.py RUN.mcap --cycle 4 --csv c4.csv

As a module: `grid, cycles = read(path)`; `grid` maps column names (x_m, y_m, z_m,
area_m2, thickness_m, compartment) to numpy arrays, each cycle is a dict with cycle,
t_start_s, t_end_s, encoding and the seven accumulator columns (sliding_m,
pressure_sliding_pa_m, work_j, work_cos2_j, work_sin2_j, contact_time_s,
pressure_time_pa_s), one value per grid node, SI units.
"""

import argparse
import json
import struct
import sys
import zlib

import numpy as np
import zstandard
from mcap.reader import NonSeekingReader

MAGIC = b"KSWEAR\x00\x02"
GRID = "knee_sim/wear/grid.bin"
PREFIX = "knee_sim/wear/cycle_"
COLUMNS = ["sliding_m", "pressure_sliding_pa_m", "work_j", "work_cos2_j",
           "work_sin2_j", "contact_time_s", "pressure_time_pa_s"]
GRID_COLUMNS = ["x_m", "y_m", "z_m", "area_m2", "thickness_m"]


def unframe(body):
    raw = zstandard.ZstdDecompressor().decompressobj().decompress(body)
    if raw[:8] != MAGIC:
        raise ValueError("not knee_sim wear data (no KSWEAR magic)")
    (n,) = struct.unpack_from("<I", raw, 8)
    return raw, json.loads(raw[12:12 + n]), raw[12 + n:]


def decode_grid(body):
    raw, h, p = unframe(body)
    assert h["format"] == "knee_sim/wear_grid" and h["version"] == 2, h
    n = h["nodes"]
    g = {c: np.frombuffer(p, "<f8", n, 8 * n * k) for k, c in enumerate(GRID_COLUMNS)}
    g["compartment"] = np.frombuffer(p, "u1", n, 40 * n)
    g["crc32"] = zlib.crc32(raw)
    g["neighbours"] = lattice(g["x_m"], g["z_m"])
    return g


def lattice(x, z):
    """Per node the (i-1, j), (i, j-1), (i-1, j-1) lattice neighbours that come earlier in
    grid order (-1: none), or None when the positions are not a lattice."""
    def step(v):
        d = np.abs(np.diff(v))
        d = d[d > 1e-9]
        return d.min() if d.size else None
    hx, hz = step(x), step(z)
    if hx is None or hz is None:
        return None
    fi, fj = (x - x.min()) / hx, (z - z.min()) / hz
    i, j = np.floor(fi + 0.5), np.floor(fj + 0.5)
    if np.any(np.abs(fi - i) > 1e-3) or np.any(np.abs(fj - j) > 1e-3):
        return None
    at = {}
    for k, key in enumerate(zip(i.astype(int).tolist(), j.astype(int).tolist())):
        if key in at:
            return None
        at[key] = k
    nb = []
    for k, (a, b) in enumerate(zip(i.astype(int).tolist(), j.astype(int).tolist())):
        row = []
        for da, db in ((-1, 0), (0, -1), (-1, -1)):
            m = at.get((a + da, b + db), -1)
            row.append(m if m < k else -1)
        nb.append(row)
    return nb


def varint(p, at):
    """The zigzag LEB128 integer at byte `at` of p, and the byte after it."""
    z, shift = 0, 0
    while True:
        b = p[at]
        at += 1
        z |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return (z >> 1) ^ -(z & 1), at


def decode_cycle(body, grid):
    _, h, p = unframe(body)
    assert h["format"] == "knee_sim/wear_cycle" and h["version"] == 2, h
    n = len(grid["x_m"])
    if h["nodes"] != n or h["grid_crc32"] != grid["crc32"]:
        raise ValueError("the cycle was written for another grid")
    assert h["columns"] == COLUMNS, h["columns"]
    mask = np.unpackbits(np.frombuffer(p, "u1", (n + 7) // 8), bitorder="little")[:n]
    contact = np.nonzero(mask)[0]
    at = (n + 7) // 8
    out = {k: h[k] for k in ("cycle", "t_start_s", "t_end_s", "encoding")}
    nb = grid["neighbours"]
    if (nb is None) != (h["predictor"] == "previous"):
        raise ValueError("predictor %s does not fit the grid" % h["predictor"])
    for c, name in enumerate(COLUMNS):
        col = np.zeros(n)
        if h["encoding"] == "exact":
            col[contact] = np.frombuffer(p, "<f8", len(contact), at)
            at += 8 * len(contact)
        else:
            q = h["quanta"][c]
            ints = [0] * n
            for k in contact.tolist():
                if nb is None:
                    pred = ints[k - 1] if k else 0
                else:
                    w, s, sw = nb[k]
                    pred = ((ints[w] if w >= 0 else 0) + (ints[s] if s >= 0 else 0)
                            - (ints[sw] if sw >= 0 else 0))
                r, at = varint(p, at)
                ints[k] = pred + r
            col[contact] = np.array([ints[k] for k in contact.tolist()], dtype=float) * q
        out[name] = col
    if at != len(p):
        raise ValueError("%d bytes follow the last column" % (len(p) - at))
    return out


def decode_cycle_v1(body):
    d = json.loads(body)
    assert d["format"] == "knee_sim/wear_cycle" and d["version"] == 1
    grid = {c: np.array(d[c], dtype=float) for c in GRID_COLUMNS}
    grid["compartment"] = np.array(d["compartment"], dtype=np.uint8)
    out = {k: d[k] for k in ("cycle", "t_start_s", "t_end_s")}
    out["encoding"] = "json"
    out.update({c: np.array(d[c], dtype=float) for c in COLUMNS})
    return grid, out


def read(path):
    """(grid, cycles) of a recording, cycles in the order of their index."""
    grid, cycles = None, {}
    with open(path, "rb") as f:
        for a in NonSeekingReader(f, validate_crcs=True).iter_attachments():
            if a.name == GRID:
                grid = decode_grid(a.data)
            elif a.name.startswith(PREFIX) and a.name.endswith(".json"):
                grid, c = decode_cycle_v1(a.data)
                cycles[c["cycle"]] = c
            elif a.name.startswith(PREFIX):
                if grid is None:
                    raise ValueError(a.name + " comes before " + GRID)
                c = decode_cycle(a.data, grid)
                cycles[c["cycle"]] = c
    return grid, [cycles[k] for k in sorted(cycles)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="RUN.mcap written by knee_sim simulate --out")
    ap.add_argument("--cycle", type=int, help="cycle index to write (default: the last)")
    ap.add_argument("--csv", help="write that cycle's nodes and accumulators here")
    ap.add_argument("--json", action="store_true",
                    help="print the cycles' per-column sums as JSON")
    a = ap.parse_args()
    grid, cycles = read(a.run)
    if not cycles:
        sys.exit("%s: no knee_sim wear cycles" % a.run)
    if a.json:
        print(json.dumps([{k: (float(np.sum(v)) if isinstance(v, np.ndarray) else v)
                           for k, v in c.items()} for c in cycles]))
    else:
        for c in cycles:
            print("cycle %d  %.3f-%.3f s  %s  %d nodes in contact" % (
                c["cycle"], c["t_start_s"], c["t_end_s"], c["encoding"],
                int(np.count_nonzero(c["contact_time_s"]))))
    if a.csv:
        c = cycles[-1] if a.cycle is None else next(x for x in cycles if x["cycle"] == a.cycle)
        cols = GRID_COLUMNS + ["compartment"] + COLUMNS
        data = np.column_stack([grid[k] for k in GRID_COLUMNS + ["compartment"]]
                               + [c[k] for k in COLUMNS])
        np.savetxt(a.csv, data, delimiter=",", header=",".join(cols), comments="",
                   fmt="%.17g")


if __name__ == "__main__":
    main()
