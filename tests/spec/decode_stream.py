#!/usr/bin/env python3
"""An independent decoder of knotstream stream-kind codec streams, written from
docs/codec-format.md alone (Python 3, standard library only).

    decode_stream.py STREAM.hex [--expect EXPECTED.csv] [-o OUT.csv]

STREAM.hex is a codec stream in the text form of tests/codec/golden/README.md (descriptor, batch
and sync lines). The decode (frame indices 0 .. the last batch's last frame) is written as CSV in
the format of docs/formats.md ("CSV"; labels M0, M1, ..., frame = the descriptor's first frame
number + index). With --expect it is compared with that file byte for byte, and a decoder that
starts at each sync point must give the same rows from the sync point's next frame on.
Exit 0 when everything matches.
"""
import argparse
import decimal
import math
import struct
import sys


class RangeDecoder:
    """docs/codec-format.md, "Entropy coding": the range decoder."""

    def __init__(self, data):
        self.data, self.pos = data, 0
        self.range, self.code = 0xFFFFFFFF, 0
        for _ in range(4):
            self.code = (self.code << 8) | self._next()

    def _next(self):
        b = self.data[self.pos] if self.pos < len(self.data) else 0  # zeros past the end
        self.pos += 1
        return b

    def _normalise(self):
        while self.range < (1 << 24):
            self.range = (self.range << 8) & 0xFFFFFFFF
            self.code = ((self.code << 8) | self._next()) & 0xFFFFFFFF

    def bit(self, m):
        """A modelled bit; m is a one-element list holding p (probability of 0, in 1/4096)."""
        bound = (self.range >> 12) * m[0]
        if self.code < bound:
            self.range = bound
            m[0] += (4096 - m[0]) >> 4
            b = 0
        else:
            self.code -= bound
            self.range -= bound
            m[0] -= m[0] >> 4
            b = 1
        self._normalise()
        return b

    def plain(self):
        self.range >>= 1
        b = 1 if self.code >= self.range else 0
        if b:
            self.code -= self.range
        self._normalise()
        return b


def bit_model():
    return [2048]


class UIntModel:
    def __init__(self):
        self.prefix = [bit_model() for _ in range(24)]
        self.lead = [[bit_model() for _ in range(3)] for _ in range(24)]

    def decode(self, rc):
        k = 0
        while k < 62 and rc.bit(self.prefix[min(k, 23)]) == 1:
            k += 1
        row, acc = self.lead[min(k, 23)], 1
        for i in range(k):
            b = rc.bit(row[0]) if i == 0 else rc.bit(row[1 + (acc & 1)]) if i == 1 else rc.plain()
            acc = (acc << 1) | b
        return acc - 1


class Flags:
    """The zero flags (4 models, by ctx) and the sign model of a signed integer."""

    def __init__(self):
        self.zero = [bit_model() for _ in range(4)]
        self.sign = bit_model()


class IntModel(Flags):
    def __init__(self):
        super().__init__()
        self.magnitude = UIntModel()


def decode_int(rc, flags, magnitude, ctx):
    if rc.bit(flags.zero[ctx]) == 0:
        return 0
    negative = rc.bit(flags.sign)
    v = magnitude.decode(rc) + 1
    return -v if negative else v


def grid(n, make):
    return [make() for _ in range(n)]


class Models:
    """docs/codec-format.md, "Batch payload", the models table (all fresh)."""

    def __init__(self):
        self.has_event = [[bit_model(), bit_model()] for _ in range(2)]
        self.is_end = bit_model()
        self.start_time = UIntModel()
        self.knot_time = [UIntModel(), UIntModel()]
        self.knot_step = UIntModel()  # version 3
        self.anchored = bit_model()  # version 3
        # version 3: has_event in a run [min(2, batch's last frame - the last knot's)][not first event]
        self.has_event_near = [[bit_model(), bit_model()] for _ in range(3)]
        self.pos = [grid(3, IntModel) for _ in range(8)]
        self.tan = [grid(3, IntModel) for _ in range(8)]  # version 1
        self.tan_flags = [[grid(7, Flags) for _ in range(3)] for _ in range(8)]  # version 2
        self.tan_magnitude = [[grid(3, UIntModel) for _ in range(3)] for _ in range(8)]
        self.start_abs = grid(3, IntModel)
        self.start_pos = grid(3, IntModel)
        self.start_tan = grid(3, IntModel)


def activity(r):
    return min(7, (abs(r[0]) + abs(r[1]) + abs(r[2])).bit_length())


def div_round(a, d):
    """a / d rounded half away from zero, integers, d > 0."""
    return (a + d // 2) // d if a >= 0 else -((-a + d // 2) // d)


def tangent_context(r):
    if r == 0:
        return 0
    size = 0 if abs(r) < 2 else 1 if abs(r) < 4 else 2
    return 1 + 2 * size + (1 if r < 0 else 0)


class Channel:
    def __init__(self):
        self.in_run = False
        self.last = None  # (frame, P, V) in grid units
        self.act_p = self.act_v = 0
        self.anchor = [0, 0, 0]  # version 3: the running mean of the knot positions
        self.runs = []  # each a list of knots (frame, P, V); the last one may still grow


def varint(data, pos):
    v, shift = 0, 0
    while True:
        b = data[pos]
        pos += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return v, pos


def unzigzag(u):
    return (u >> 1) ^ -(u & 1)


class Decoder:
    def __init__(self, descriptor):
        d = descriptor
        if d[:4] != b"KSCD" or d[5] != 1:
            raise ValueError("not a stream-kind codec descriptor")
        self.version = d[4]
        self.bound, self.qp, self.rate = struct.unpack_from("<ddd", d, 8)
        self.divisor, n, self.latency, self.batch_frames = struct.unpack_from("<IIII", d, 32)
        (self.first_frame_number,) = struct.unpack_from("<q", d, 48)
        self.qv = self.qp / float(self.divisor)
        self.ch = [Channel() for _ in range(n)]
        self.models = Models()
        self.expected = 0
        self.through = -1

    def apply_sync(self, s):
        if s[0] != self.version:
            raise ValueError("sync point of another version")
        nxt, pos = varint(s, 1)
        n, pos = varint(s, pos)
        if n != len(self.ch):
            raise ValueError("channel count")
        for c in self.ch:
            flags = s[pos]
            pos += 1
            c.in_run, has_last = bool(flags & 1), bool(flags & 2)
            c.last, c.act_p, c.act_v = None, 0, 0
            if not has_last:
                continue
            c.act_p, c.act_v = s[pos] & 15, s[pos] >> 4
            back, pos = varint(s, pos + 1)
            vals = []
            for _ in range(6):
                u, pos = varint(s, pos)
                vals.append(unzigzag(u))
            c.last = (nxt - back, vals[:3], vals[3:])
            if c.in_run and not (c.runs and c.runs[-1][-1][0] == c.last[0]):
                c.runs.append([c.last])
        if pos != len(s):
            raise ValueError("trailing bytes in the sync point")
        self.models = Models()
        self.expected = nxt
        self.through = max(self.through, nxt - 1)

    def decode_batch(self, payload):
        delta, pos = varint(payload, 0)
        head, pos = varint(payload, pos)
        first = self.expected + delta
        last = first + (head >> 1) - 1
        if head & 1:
            self.models = Models()
            for c in self.ch:
                c.anchor = list(c.last[1]) if c.last is not None else [0, 0, 0]
        rc, m = RangeDecoder(payload[pos:]), self.models
        for c in self.ch:
            i, dense = 0, False  # dense: the previous event in this batch was a one-frame step
            while rc.bit(self._has_event_model(m, c, last, i)):
                if not c.in_run:
                    self._run_start(rc, m, c, last)
                    dense = False
                elif rc.bit(m.is_end):
                    c.in_run, dense = False, False
                else:
                    dense = self._knot(rc, m, c, last, i, dense)
                i += 1
        self.expected = last + 1
        self.through = max(self.through, last)

    def _has_event_model(self, m, c, last, i):
        if self.version >= 3 and c.in_run:
            return m.has_event_near[max(0, min(2, last - c.last[0]))][0 if i == 0 else 1]
        return m.has_event[1 if c.in_run else 0][0 if i == 0 else 1]

    def _run_start(self, rc, m, c, last):
        t0 = last - m.start_time.decode(rc)
        p, ctx = [], 2
        for a in range(3):
            if c.last is not None:
                r = decode_int(rc, m.start_pos[a], m.start_pos[a].magnitude, ctx)
                p.append(c.last[1][a] + r)
            else:
                r = decode_int(rc, m.start_abs[a], m.start_abs[a].magnitude, ctx)
                p.append(r)
            ctx = 1 if r == 0 else 0
        v, ctx = [], 2
        for a in range(3):
            r = decode_int(rc, m.start_tan[a], m.start_tan[a].magnitude, ctx)
            v.append(r)
            ctx = 1 if r == 0 else 0
        c.in_run, c.last = True, (t0, p, v)
        c.anchor = list(p)
        c.runs.append([c.last])

    def _knot(self, rc, m, c, last, i, dense):
        t_last, p0, v0 = c.last
        if self.version >= 3 and dense:
            t = t_last + 1 + m.knot_step.decode(rc)
        else:
            t = last - m.knot_time[0 if i == 0 else 1].decode(rc)
        dt = t - t_last
        pred = [p0[a] + div_round(v0[a] * dt, self.divisor) for a in range(3)]
        if self.version >= 3 and dt == 1 and rc.bit(m.anchored):
            pred = list(c.anchor)
        p, rp, ctx = [], [], 2
        for a in range(3):
            pm = m.pos[c.act_p][a]
            r = decode_int(rc, pm, pm.magnitude, ctx)
            rp.append(r)
            p.append(pred[a] + r)
            ctx = 1 if r == 0 else 0
        v, rv, ctx = [], [], 2
        for a in range(3):
            if self.version >= 2:
                tc = tangent_context(rp[a])
                size = 0 if tc == 0 else (tc - 1) // 2
                r = decode_int(rc, m.tan_flags[c.act_v][a][tc], m.tan_magnitude[c.act_v][a][size], ctx)
            else:
                tm = m.tan[c.act_v][a]
                r = decode_int(rc, tm, tm.magnitude, ctx)
            rv.append(r)
            v.append(v0[a] + r)
            ctx = 1 if r == 0 else 0
        c.last = (t, p, v)
        c.runs[-1].append(c.last)
        c.act_p, c.act_v = activity(rp), activity(rv)
        if self.version >= 3:
            c.anchor = [c.anchor[a] + ((p[a] - c.anchor[a]) >> 3) for a in range(3)]
        return dt == 1

    def sample(self, ci, f):
        """docs/codec-format.md, "Reconstruction": the sample, or None when missing."""
        for run in self.ch[ci].runs:
            if not run[0][0] <= f <= run[-1][0]:
                continue
            if f == run[-1][0]:
                return [float(x) * self.qp for x in run[-1][1]]
            j = max(k for k in range(len(run)) if run[k][0] <= f)
            (ta, pa, va), (tb, pb, vb) = run[j], run[j + 1]
            dt = float(tb - ta)
            s = float(f - ta) / dt
            s2 = s * s
            s3 = s2 * s
            h00 = 2.0 * s3 - 3.0 * s2 + 1.0
            h10 = (s3 - 2.0 * s2 + s) * dt
            h01 = 3.0 * s2 - 2.0 * s3
            h11 = (s3 - s2) * dt
            qp, qv = self.qp, self.qv
            return [h00 * (float(pa[a]) * qp) + h10 * (float(va[a]) * qv) + h01 * (float(pb[a]) * qp)
                    + h11 * (float(vb[a]) * qv) for a in range(3)]
        return None


def number(x):
    """docs/formats.md, "CSV": std::to_chars(double), shortest round trip, fixed or scientific."""
    if x == 0:
        return "-0" if math.copysign(1.0, x) < 0 else "0"
    sign, digits, exp = decimal.Decimal(repr(x)).normalize().as_tuple()
    ds, n = "".join(map(str, digits)), len(digits)
    if exp >= 0:
        fixed = ds + "0" * exp
    elif n + exp > 0:
        fixed = ds[:n + exp] + "." + ds[n + exp:]
    else:
        fixed = "0." + "0" * (-exp - n) + ds
    e = n - 1 + exp
    sci = ds[0] + ("." + ds[1:] if n > 1 else "") + "e" + ("-" if e < 0 else "+") + "%02d" % abs(e)
    return ("-" if sign else "") + (fixed if len(fixed) <= len(sci) else sci)


def csv_rows(dec, frames):
    rows = []
    for f in frames:
        cells = [str(dec.first_frame_number + f), number(f / dec.rate) if dec.rate > 0 else ""]
        for c in range(len(dec.ch)):
            p = dec.sample(c, f)
            cells += [number(v) for v in p] if p else ["", "", ""]
        rows.append(",".join(cells) + "\n")
    return rows


def read_stream(path):
    descriptor, records = None, []
    for line in open(path):
        w = line.split()
        if w and w[0] == "descriptor":
            descriptor = bytes.fromhex(w[1])
        elif w and w[0] in ("batch", "sync"):
            records.append((w[0], bytes.fromhex(w[-1])))
    return descriptor, records


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stream")
    ap.add_argument("--expect")
    ap.add_argument("-o", "--output")
    args = ap.parse_args()
    descriptor, records = read_stream(args.stream)
    dec = Decoder(descriptor)
    for kind, data in records:
        if kind == "batch":
            dec.decode_batch(data)
    frames = range(dec.through + 1)
    header = "frame,time_s" + "".join(",M%d_%s" % (c, a) for c in range(len(dec.ch)) for a in "xyz") + "\n"
    text = header + "".join(csv_rows(dec, frames))
    if args.output:
        open(args.output, "w", newline="").write(text)
    if not args.expect:
        return 0
    expected = open(args.expect, newline="").read()
    ok = text == expected
    if not ok:
        for i, (a, b) in enumerate(zip(text.splitlines(), expected.splitlines())):
            if a != b:
                print("line %d differs:\n  decoded  %s\n  expected %s" % (i + 1, a, b), file=sys.stderr)
                break
        else:
            print("line counts differ", file=sys.stderr)
    full = text.splitlines(keepends=True)
    for at, (kind, data) in enumerate(records):
        if kind != "sync":
            continue
        late = Decoder(descriptor)
        late.apply_sync(data)
        start = late.through + 1
        for k, d in records[at + 1:]:
            if k == "batch":
                late.decode_batch(d)
        if csv_rows(late, range(start, late.through + 1)) != full[1 + start:]:
            print("a decoder starting at sync point %d differs" % at, file=sys.stderr)
            ok = False
    print("%s: %d frames x %d channels, %s" % (args.stream, len(frames), len(dec.ch),
                                               "as expected" if ok else "DIFFERENT"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
