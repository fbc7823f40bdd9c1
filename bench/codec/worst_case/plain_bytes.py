#!/usr/bin/env python3
"""The samples of a knotstream CSV stored plainly at the grid step q = 1.1 x ErrLim: per channel and
axis the integers round(x / q) in the fixed bit width of their range with a 5-byte header (offset,
width), and a presence bit per frame for a channel with gaps. Usage: plain_bytes.py CSV ERRLIM_MM;
prints bytes (tests/session/worst_case_test.cpp computes the same)."""
import csv, math, sys
path, bound_mm = sys.argv[1], float(sys.argv[2])
q = 1.1 * bound_mm
rows = list(csv.reader(open(path)))
hdr, data = rows[0], rows[1:]
nch = (len(hdr) - 2) // 3
bits = 0  # + a 5-byte header (offset, width) per channel-axis, below
for c in range(nch):
    cols = [2 + 3*c + a for a in range(3)]
    present = [r for r in data if r[cols[0]] != ""]
    if len(present) < len(data): bits += len(data)
    for col in cols:
        v = [round(float(r[col]) / q) for r in present]
        if v:
            bits += len(v) * math.ceil(math.log2(max(v) - min(v) + 1)) + 40
print(math.ceil(bits / 8))
