#!/usr/bin/env python3
"""An independent decoder of knotstream recording files (.ksr, version 1 and 2) of one epoch, of
any spline kind, written from docs/protocol.md and docs/codec-format.md alone (Python 3, standard
library; the stream kind's codec is decode_stream.py, the natural kinds' is here).

    decode_recording.py FILE.ksr --expect EXPECTED.csv

Decodes the first epoch as docs/protocol.md §6.3 says (frames first_frame .. first_frame + T)
into docs/formats.md's CSV and compares it with EXPECTED.csv byte for byte; then, for each SYNC
with a state, a decoder that starts there must give, from SYNC.frame on, the same rows except the
samples §4.14 says it cannot have. Every CRC is checked. A DESCRIPTOR's channel table (§4.12.1)
scales each channel's samples by 2^-scale_exponent; PARAMETERS, ANALOG_SETUP and ANALOG
(§4.21-4.23) are read and checked as far as the standard library can (their zstd frames' headers,
not their content). Exit 0 when everything matches.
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


DESCRIPTOR, KNOTS, SYNC, SKIP, PARAMETERS, ANALOG_SETUP, ANALOG = 0x10, 0x11, 0x12, 0x15, 0x18, 0x19, 0x1A


def zigzag(v):
    return (v >> 1) ^ -(v & 1)


def zstd_content_size(frame):
    """RFC 8878 §3.1.1: the Frame_Content_Size of a zstd frame header (None when absent)."""
    if int.from_bytes(frame[:4], "little") != 0xFD2FB528 or len(frame) < 5:
        raise ValueError("not a zstd frame")
    fhd = frame[4]
    fcs_flag, single_segment, dict_flag = fhd >> 6, (fhd >> 5) & 1, fhd & 3
    at = 5 + (0 if single_segment else 1) + (0, 1, 2, 4)[dict_flag]
    size = (1 if single_segment else 0, 2, 4, 8)[fcs_flag]
    if size == 0:
        return None
    if len(frame) < at + size:
        raise ValueError("zstd frame header cut short")
    v = int.from_bytes(frame[at:at + size], "little")
    return v + 256 if size == 2 else v


def check_frame(frame, size, what):
    """§4.21/§4.23: one zstd frame whose header states `size` as its content size."""
    if zstd_content_size(frame) != size:
        raise ValueError("%s: the zstd frame does not state its size %d" % (what, size))


def channel_table(b, n, count, text, signed_exponent):
    """§4.12.1 (version 1: u16 counts, str8, i8) or §9.3 (varints, vstr, zigzag)."""
    runs = count()
    if not 1 <= runs <= n:
        raise ValueError("channel table run count out of range")
    table = []
    for _ in range(runs):
        c, kind, unit, bound, e = count(), b.u(1), text().decode(), b.f64(), signed_exponent()
        if c < 1 or len(table) + c > n or not -64 <= e <= 64 or not bound >= 0 or bound == float("inf"):
            raise ValueError("channel table run out of range")
        table += [{"kind": kind, "unit": unit, "error_bound": bound, "scale_exponent": e}] * c
    if len(table) != n:
        raise ValueError("channel table does not cover the channels")
    return table


def descriptor_channels(d, b, version):
    if d["units"] == 1:
        return [{"kind": 1, "unit": "mm", "error_bound": d["error_bound_mm"], "scale_exponent": 0}] * len(d["labels"])
    if d["units"] != 2:
        raise ValueError("unknown units %d" % d["units"])
    if version == 1:
        return channel_table(b, len(d["labels"]), lambda: b.u(2), lambda: b.take(b.u(1)),
                             lambda: int.from_bytes(b.take(1), "little", signed=True))
    return channel_table(b, len(d["labels"]), b.varint, lambda: b.take(b.varint()), lambda: zigzag(b.varint()))


def analog_values(r):
    """§4.23: the coded values' bounds and their zstd frame's stated size (its content needs zstd)."""
    if not 1 <= r["frame_count"] or not 1 <= r["channel_count"] or r["coding"] not in (1, 2, 3, 4):
        raise ValueError("ANALOG field out of range")
    if not 1 <= r["value_count"] <= 1 << 24 or r["value_count"] % (r["frame_count"] * r["channel_count"]):
        raise ValueError("ANALOG value count out of range")
    # Codings 1 and 4 hold 4-byte words, 2 and 3 2-byte words.
    check_frame(r["values"], r["value_count"] * (4 if r["coding"] in (1, 4) else 2), "ANALOG")
    return r


def analog_setup(b, count, text):
    r = {"rate_hz": b.f64(), "samples_per_frame": count(), "general_scale": b.f64()}
    r["channels"] = [{"label": text().decode(), "description": text().decode(), "unit": text().decode(),
                      "scale": b.f64(), "offset": b.f64()} for _ in range(count())]
    if not r["rate_hz"] > 0 or not 1 <= r["samples_per_frame"] <= 65535 or not r["channels"]:
        raise ValueError("ANALOG_SETUP field out of range")
    return r


def parameters(r):
    if r["format"] == 0 or not 1 <= r["plain_size"] <= 1 << 24:
        raise ValueError("PARAMETERS field out of range")
    check_frame(r["section"], r["plain_size"], "PARAMETERS")
    return r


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
            d["channels"] = descriptor_channels(d, b, 1)
            d["codec"] = b.take(b.u(4))
            yield DESCRIPTOR, d
        elif rtype == KNOTS:
            yield KNOTS, {"seq": b.u(8), "epoch": b.u(4), "frame_begin": b.u(8), "frame_end": b.u(8),
                          "payload": b.take(b.u(4))}
        elif rtype == SYNC:
            yield SYNC, {"seq": b.u(8), "epoch": b.u(4), "frame": b.u(8), "state": b.take(b.u(4))}
        elif rtype == SKIP:
            yield SKIP, {}
        elif rtype == PARAMETERS:
            yield PARAMETERS, parameters({"seq": b.u(8), "format": b.u(1), "processor": b.u(1), "plain_size": b.u(4),
                                          "section": b.take(b.u(4))})
        elif rtype == ANALOG_SETUP:
            b.u(8)  # seq
            yield ANALOG_SETUP, analog_setup(b, lambda: b.u(2), lambda: b.take(b.u(1)))
        elif rtype == ANALOG:
            yield ANALOG, analog_values({"seq": b.u(8), "frame_begin": b.u(8), "frame_count": b.u(4),
                                         "channel_count": b.u(2), "coding": b.u(1), "value_count": b.u(4),
                                         "values": b.take(b.u(4))})
        # other types: skipped by their length (§3.4)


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
                d["labels"] = labels
                d["channels"] = descriptor_channels(d, b, 2)
                d["codec"] = b.rest()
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
            elif rtype == PARAMETERS:
                yield PARAMETERS, parameters({"format": b.u(1), "processor": b.u(1), "plain_size": b.varint(),
                                              "section": b.rest()})
            elif rtype == ANALOG_SETUP:
                yield ANALOG_SETUP, analog_setup(b, b.varint, lambda: b.take(b.varint()))
            elif rtype == ANALOG:
                yield ANALOG, analog_values({"frame_begin": b.varint(), "frame_count": b.varint(),
                                             "channel_count": b.varint(), "coding": b.u(1),
                                             "value_count": b.varint(), "values": b.rest()})


def rows(dec, desc, frames, missing=lambda c, f: False):
    out = []
    for n in frames:
        i = n - desc["first_frame"]
        cells = [str(n), number(i / desc["rate_hz"])]
        for c in range(len(dec.ch)):
            p = None if missing(c, i) else dec.sample(c, i)
            # §4.12.1: the codec gives the channel's values times 2^e (exact both ways).
            e = desc["channels"][c]["scale_exponent"]
            cells += [number(v * 2.0 ** -e) for v in p] if p else ["", "", ""]
        out.append(",".join(cells) + "\n")
    return out


def runs(channels):
    return sum(1 for i, c in enumerate(channels) if i == 0 or c != channels[i - 1])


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
    analog = sum(1 for k, _ in recs if k in (PARAMETERS, ANALOG_SETUP, ANALOG))
    print("%s: version %d, %d frames x %d channels (%d runs), %d late joins, %d parameter/analog records, %s" % (
        sys.argv[1], version, len(full), len(dec.ch), runs(desc["channels"]), joins, analog,
        "as expected" if ok else "DIFFERENT"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
