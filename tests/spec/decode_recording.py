#!/usr/bin/env python3
"""An independent decoder of knotstream recording files (.ksr, version 1 and 2) of one epoch, of
any spline kind, written from docs/protocol.md and docs/codec-format.md alone (Python 3, standard
library; the stream kind's codec is decode_stream.py, the natural kinds' is here).

    decode_recording.py FILE.ksr --expect EXPECTED.csv

Decodes the first epoch as docs/protocol.md §6.3 says (frames first_frame .. first_frame + T)
into docs/formats.md's CSV and compares it with EXPECTED.csv byte for byte; then, for each SYNC
with a state, a decoder that starts there must give, from SYNC.frame on, the same rows except the
samples §4.14 says it cannot have. Every CRC is checked. Exit 0 when everything matches.
"""
import os
import struct
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from decode_stream import (Decoder, IntModel, RangeDecoder, UIntModel, activity, bit_model,  # noqa: E402
                           decode_int, div_round, grid, number, varint)


class NaturalDecoder:
    """docs/codec-format.md, "Offline and sync payloads" and "Reconstruction", natural kinds."""

    def __init__(self, descriptor):
        self.sync_kind = descriptor[5] == 3
        (self.qp,) = struct.unpack_from("<d", descriptor, 16)
        (n,) = struct.unpack_from("<I", descriptor, 36)
        self.runs = [[] for _ in range(n)]  # per channel: (frames, values in mm, moments)
        self.ch, self.through = self.runs, -1

    def decode_batch(self, payload):
        frames, pos = varint(payload, 0)
        first, pos = varint(payload, pos)
        count, pos = varint(payload, pos)
        rc = RangeDecoder(payload[pos:])
        has_run, run_offset, run_length = [bit_model(), bit_model()], UIntModel(), UIntModel()
        gap, key_count, key_gap = grid(8, UIntModel), UIntModel(), UIntModel()
        pos_m = [grid(3, IntModel) for _ in range(8)]
        start_abs, start_pos = grid(3, IntModel), grid(3, IntModel)
        keys = []
        if self.sync_kind:
            prev = -1
            for _ in range(key_count.decode(rc)):
                prev = prev + 1 + key_gap.decode(rc)
                keys.append(prev)
        for c in range(first, first + count):
            cursor, last, act, ri = 0, None, 0, 0
            while rc.bit(has_run[0 if ri == 0 else 1]):
                t0 = cursor + run_offset.decode(rc)
                t1 = t0 + run_length.decode(rc)
                if self.sync_kind:
                    xs = [k for k in keys if t0 <= k <= t1]
                else:
                    xs, prev_gap = [t0], 0
                    while xs[-1] != t1:
                        g = gap[min(7, prev_gap.bit_length())].decode(rc) + 1
                        xs.append(xs[-1] + g)
                        prev_gap = g
                values = []
                for i in range(len(xs)):
                    if i == 0:
                        pred = last if last is not None else [0, 0, 0]
                        models = start_pos if last is not None else start_abs
                    else:
                        p1 = values[i - 1]
                        pred = list(p1)
                        if i >= 2:
                            p0, dt, dt0 = values[i - 2], xs[i] - xs[i - 1], xs[i - 1] - xs[i - 2]
                            for a in range(3):
                                d = p1[a] - p0[a]
                                if abs(d) < (1 << 40) and dt < (1 << 22):
                                    pred[a] = p1[a] + div_round(d * dt, dt0)
                        models = pos_m[act]
                    res, ctx = [], 2
                    for a in range(3):
                        r = decode_int(rc, models[a], models[a].magnitude, ctx)
                        res.append(r)
                        ctx = 1 if r == 0 else 0
                    values.append([pred[a] + res[a] for a in range(3)])
                    if i > 0:
                        act = activity(res)
                y = [[float(v) * self.qp for v in p] for p in values]
                self.runs[c].append((xs, y, moments(xs, y)))
                last, cursor, ri = values[-1], t1 + 2, ri + 1
        if first + count == len(self.runs):
            self.through = frames - 1

    def sample(self, c, f):
        for xs, y, m in self.runs[c]:
            if not xs[0] <= f <= xs[-1]:
                continue
            if f == xs[-1]:
                return y[-1]
            j = max(k for k in range(len(xs)) if xs[k] <= f)
            xa, xb = xs[j], xs[j + 1]
            h = float(xb - xa)
            A, B = (float(xb) - f) / h, (f - float(xa)) / h
            ca, cb = (A * A * A - A) * h * h / 6.0, (B * B * B - B) * h * h / 6.0
            return [A * y[j][a] + B * y[j + 1][a] + ca * m[j][a] + cb * m[j + 1][a] for a in range(3)]
        return None


def moments(x, y):
    """natural_moments: the Thomas algorithm, in the spec's order."""
    n = len(x)
    m = [[0.0] * 3 for _ in range(n)]
    if n < 3:
        return m
    cp, dp = [0.0] * n, [[0.0] * 3 for _ in range(n)]
    for i in range(1, n - 1):
        h0, h1 = float(x[i] - x[i - 1]), float(x[i + 1] - x[i])
        b, a = 2.0 * (h0 + h1), h0 if i > 1 else 0.0
        denom = b - a * cp[i - 1]
        cp[i] = h1 / denom
        for k in range(3):
            r = 6.0 * ((1.0 / h1) * (y[i + 1][k] - y[i][k]) - (1.0 / h0) * (y[i][k] - y[i - 1][k]))
            prev = dp[i - 1][k] if i > 1 else 0.0
            dp[i][k] = (1.0 / denom) * (r - a * prev)
    m[n - 2] = list(dp[n - 2])
    for i in range(n - 3, 0, -1):
        m[i] = [dp[i][k] - cp[i] * m[i + 1][k] for k in range(3)]
    return m


def crc32c(data):
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


class Reader:
    def __init__(self, data, pos=0):
        self.d, self.p = data, pos

    def take(self, n):
        if self.p + n > len(self.d):
            raise ValueError("truncated")
        self.p += n
        return self.d[self.p - n:self.p]

    def u(self, n):
        return int.from_bytes(self.take(n), "little")

    def f64(self):
        return struct.unpack("<d", self.take(8))[0]

    def varint(self):
        v, shift = 0, 0
        while True:
            b = self.u(1)
            v |= (b & 0x7F) << shift
            shift += 7
            if b < 0x80:
                return v

    def rest(self):
        return self.take(len(self.d) - self.p)


DESCRIPTOR, KNOTS, SYNC, SKIP = 0x10, 0x11, 0x12, 0x15


def records_v1(data):
    """§7: records framed as §3.2."""
    r = Reader(data, 16)
    while r.p + 12 <= len(data):
        start = r.p
        rtype, _flags, length = r.u(2), r.u(2), r.u(4)
        if r.p + length + 4 > len(data):
            return  # cut short: discarded
        body = r.take(length)
        if crc32c(data[start:r.p]) != r.u(4):
            raise ValueError("bad record CRC")
        b = Reader(body)
        if rtype == DESCRIPTOR:
            d = {"seq": b.u(8), "session": b.take(16), "epoch": b.u(4), "rate_hz": b.f64(),
                 "first_frame": b.u(8), "error_bound_mm": b.f64(), "units": b.u(1)}
            b.take(b.u(1)), b.take(b.u(1))  # device model, serial
            d["labels"] = [b.take(b.u(1)).decode() for _ in range(b.u(2))]
            d["codec"] = b.take(b.u(4))
            yield DESCRIPTOR, d
        elif rtype == KNOTS:
            yield KNOTS, {"seq": b.u(8), "epoch": b.u(4), "frame_begin": b.u(8), "frame_end": b.u(8),
                          "payload": b.take(b.u(4))}
        elif rtype == SYNC:
            yield SYNC, {"seq": b.u(8), "epoch": b.u(4), "frame": b.u(8), "state": b.take(b.u(4))}
        elif rtype == SKIP:
            yield SKIP, {}


def records_v2(data):
    """§9.5: CRC-checked blocks of compact records (§9.3); only the state §9.2 needs is kept."""
    r = Reader(data, 16)
    position = None
    while r.p < len(data):
        start = r.p
        try:
            length = r.varint()
            block = r.take(length)
            crc = r.u(4)
        except ValueError:
            return  # cut short: discarded
        if crc32c(data[start:r.p - 4]) != crc:
            raise ValueError("bad block CRC")
        br = Reader(block)
        while br.p < len(block):
            rtype = br.u(1) & 0x7F
            b = Reader(br.take(br.varint()))
            if rtype == DESCRIPTOR:
                d = {"seq": b.varint(), "session": b.take(16), "epoch": b.varint(), "rate_hz": b.f64(),
                     "first_frame": b.varint(), "error_bound_mm": b.f64(), "units": b.u(1)}
                b.take(b.varint()), b.take(b.varint())  # device model, serial
                n = b.varint()
                if b.u(1) != 0:
                    raise ValueError("zstd-coded labels: not supported here (no zstd in the standard library)")
                labels, prev = [], b""
                for _ in range(n):
                    shared = b.u(1)
                    prev = prev[:shared] + b.take(b.varint())
                    labels.append(prev.decode())
                d["labels"], d["codec"] = labels, b.rest()
                position = d["first_frame"]  # (a new epoch of the same session would keep it)
                yield DESCRIPTOR, d
            elif rtype == KNOTS:
                h = b.varint()
                begin = b.varint() if h & 1 else position
                if h & 2:
                    for _ in range(b.varint()):
                        b.varint(), b.varint(), b.varint()  # carried GAP: channel, end, frame_count
                position = begin + (h >> 2)
                yield KNOTS, {"frame_begin": begin, "frame_end": position, "payload": b.rest()}
            elif rtype == SYNC:
                if b.p == len(b.d):  # bare: frame = position, no state
                    yield SYNC, {"frame": position, "state": b""}
                else:
                    b.varint(), b.varint()  # seq, epoch
                    position = b.varint()
                    yield SYNC, {"frame": position, "state": b.rest()}
            elif rtype == SKIP:
                position = None
                yield SKIP, {}


def rows(dec, desc, frames, missing=lambda c, f: False):
    out = []
    for n in frames:
        i = n - desc["first_frame"]
        cells = [str(n), number(i / desc["rate_hz"])]
        for c in range(len(dec.ch)):
            p = None if missing(c, i) else dec.sample(c, i)
            cells += [number(v) for v in p] if p else ["", "", ""]
        out.append(",".join(cells) + "\n")
    return out


def main():
    if len(sys.argv) != 4 or sys.argv[2] != "--expect":
        print("usage: decode_recording.py FILE.ksr --expect EXPECTED.csv", file=sys.stderr)
        return 2
    data = open(sys.argv[1], "rb").read()
    if data[:8] != b"KNSTREC\0" or crc32c(data[:12]) != int.from_bytes(data[12:16], "little"):
        raise ValueError("not a recording file")
    version = int.from_bytes(data[8:10], "little")
    recs = list(records_v1(data) if version == 1 else records_v2(data))
    desc = recs[0][1]
    assert recs[0][0] == DESCRIPTOR and all(k != DESCRIPTOR for k, _ in recs[1:]), "one epoch expected"
    kind = desc["codec"][5]
    dec = (Decoder if kind == 1 else NaturalDecoder)(desc["codec"])
    last_end = desc["first_frame"]
    for kind, r in recs:
        if kind == KNOTS:
            dec.decode_batch(r["payload"])
            last_end = r["frame_end"]
    first = desc["first_frame"]
    header = "frame,time_s" + "".join(",%s_%s" % (l, a) for l in desc["labels"] for a in "xyz") + "\n"
    full = rows(dec, desc, range(first, first + dec.through + 1))
    ok = header + "".join(full) == open(sys.argv[3], newline="").read()
    if not ok:
        print("the decode differs from %s" % sys.argv[3], file=sys.stderr)
    if first + dec.through + 1 != last_end:
        print("frames end at %d, the last KNOTS.frame_end is %d" % (first + dec.through + 1, last_end), file=sys.stderr)
        ok = False
    joins = 0
    for at, (kind, r) in enumerate(recs):
        if kind != SYNC or not r["state"]:
            continue
        late = Decoder(desc["codec"])
        late.apply_sync(r["state"])
        state = [(c.last[0] if c.last else None, c.in_run) for c in late.ch]
        for k, x in recs[at + 1:]:
            if k == KNOTS:
                late.decode_batch(x["payload"])
        # §4.14: channel c lacks the frames before its last knot K_c, and K_c itself when its run
        # ended there; every other frame from SYNC.frame on is the full decode's.
        def lost(c, i):
            k, in_run = state[c]
            return k is not None and (i < k or (i == k and not in_run))
        got = rows(late, desc, range(r["frame"], first + late.through + 1))
        want = rows(dec, desc, range(r["frame"], first + dec.through + 1), lost)
        if got != want:
            print("a decoder starting at the SYNC of frame %d differs" % r["frame"], file=sys.stderr)
            ok = False
        joins += 1
    print("%s: version %d, %d frames x %d markers, %d late joins, %s" % (
        sys.argv[1], version, len(full), len(dec.ch), joins, "as expected" if ok else "DIFFERENT"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
