#!/usr/bin/env python3
"""Write the hand-made broken C3D, TRC and CSV inputs in c3d/, trc/ and csv/ (BTK-style broken samples).

Each input starts from a tiny valid file built here from the c3d.org layout (no corpus bytes), then
breaks one thing. Run from anywhere; the outputs are committed, so this only needs rerunning when
a case is added. Every input must make the reader return an error or a warning, never crash.
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def record(name, gid, body, last=False):
    """One group (gid < 0) or parameter (gid > 0) record; body follows the link word."""
    n = name.encode()
    link = 0 if last else 2 + len(body)
    return struct.pack("<bb", len(n), gid) + n + struct.pack("<h", link) + body


def param(name, gid, typ, dims, data, last=False):
    return record(name, gid, struct.pack("<bB", typ, len(dims)) + bytes(dims) + data + b"\0", last)


def valid_c3d(points=2, frames=4, processor=84):
    labels = b"".join(f"M{i:<3}".encode() for i in range(points))
    params = b"".join([
        record("POINT", -1, b"\0"),
        param("USED", 1, 2, [], struct.pack("<H", points)),
        param("SCALE", 1, 4, [], struct.pack("<f", -1.0)),
        param("RATE", 1, 4, [], struct.pack("<f", 100.0)),
        param("DATA_START", 1, 2, [], struct.pack("<H", 3)),
        param("FRAMES", 1, 2, [], struct.pack("<H", frames)),
        param("UNITS", 1, -1, [2], b"mm"),
        param("LABELS", 1, -1, [4, points], labels, last=True),
    ])
    section = bytes([1, 0x50, 1, processor]) + params
    section += b"\0" * (512 - len(section))
    header = bytearray(512)
    header[0], header[1] = 2, 0x50
    struct.pack_into("<HHHHHfHHf", header, 2, points, 0, 1, frames, 0, -1.0, 3, 0, 100.0)
    data = b"".join(struct.pack("<4f", 10.0 * f + p, 2.0, 3.0, 0.0 if (f + p) % 3 else -1.0)
                    for f in range(frames) for p in range(points))
    data += b"\0" * ((-len(data)) % 512)
    return bytes(header) + section + data


def patch(b, at, fmt, *values):
    out = bytearray(b)
    struct.pack_into(fmt, out, at, *values)
    return bytes(out)


def find_param(b, name):
    """Offset of a parameter's record (first match of its name) in the parameter section."""
    at = b.index(name.encode(), 512) - 2
    return at


def main():
    good = valid_c3d()
    cases = {
        "valid_small.c3d": good,
        "zero_length.c3d": b"",
        "truncated_header.c3d": good[:200],
        "truncated_parameters.c3d": good[:600],
        "truncated_data.c3d": good[:1024 + 40],
        "parameter_block_past_end.c3d": patch(good, 0, "<B", 250),
        "data_start_past_end.c3d": patch(patch(good, 16, "<H", 9000),
                                         find_param(good, "DATA_START") + 2 + 10 + 2 + 2, "<H", 9000),
        "data_start_zero_parameter.c3d": patch(good, find_param(good, "DATA_START") + 2 + 10 + 2 + 2, "<H", 0),
        "huge_point_count.c3d": patch(patch(good, 2, "<H", 65535),
                                      find_param(good, "USED") + 2 + 4 + 2 + 2, "<H", 65535),
        "huge_frame_count.c3d": patch(good, 8, "<H", 65535),
        "huge_dimensions.c3d": patch(good, find_param(good, "LABELS") + 2 + 6 + 2 + 2, "<BB", 255, 255),
        "negative_dimension_count.c3d": patch(good, find_param(good, "LABELS") + 2 + 6 + 2 + 1, "<b", -1),
        "negative_frame_range.c3d": patch(good, 6, "<H", 500),
        "unknown_processor.c3d": patch(good, 512 + 3, "<B", 7),
        "bad_parameter_type.c3d": patch(good, find_param(good, "RATE") + 2 + 4 + 2, "<b", 3),
        "endless_parameter_chain.c3d": patch(good, find_param(good, "LABELS") + 2 + 6, "<h", -200),
        "self_link_parameter_chain.c3d": patch(good, find_param(good, "LABELS") + 2 + 6, "<h", 1),
        "mips_flag_on_intel_bytes.c3d": valid_c3d(processor=86),
        "not_c3d.c3d": b"PK\x03\x04" + b"\0" * 600,
        # The c3d.org oddities the reader tolerates, rebuilt small: an empty parameter section
        # (sample20: the header alone), processor byte 0 and nothing else (c3dio simple.c3d), a
        # last record running into the data (sample18), POINT:USED above the header (sample27).
        "empty_parameter_section.c3d": good[:512] + bytes([1, 0x50, 1, 84]) + b"\0" * 508 + good[1024:],
        "processor_zero.c3d": patch(good, 512 + 3, "<B", 0),
        "only_signature_bytes.c3d": bytes([2, 0x50]) + b"\0" * 512 + bytes([1]) + b"\0" * 509,
        "record_runs_into_data.c3d": patch(good, find_param(good, "LABELS") + 2 + 6 + 2 + 2, "<BB", 4, 200),
        "point_used_above_header.c3d": patch(good, find_param(good, "USED") + 2 + 4 + 2 + 2, "<H", 3),
    }
    os.makedirs(os.path.join(HERE, "c3d"), exist_ok=True)
    for name, data in cases.items():
        with open(os.path.join(HERE, "c3d", name), "wb") as f:
            f.write(data)

    trc_ok = ("PathFileType\t4\t(X/Y/Z)\tx.trc\n"
              "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
              "100\t100\t2\t2\tmm\t100\t1\t2\n"
              "Frame#\tTime\tA\t\t\tB\t\t\n"
              "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
              "1\t0\t1\t2\t3\t\t\t\n"
              "2\t0.01\t1\t2\t3\t4\t5\t6\n")
    trc_cases = {
        "valid_small.trc": trc_ok,
        "zero_length.trc": "",
        "header_only.trc": trc_ok.split("Frame#")[0],
        "huge_counts.trc": trc_ok.replace("\t2\t2\tmm", "\t999999999999\t99999999\tmm"),
        "no_labels.trc": trc_ok.replace("\tA\t\t\tB\t\t", ""),
        "garbage_row.trc": trc_ok + "x\ty\tz\n",
        "nan_and_inf.trc": trc_ok + "3\t0.02\tnan\tinf\t1e400\t-0\t1e-400\t7\n",
        "metres_overflow.trc": trc_ok.replace("\tmm\t", "\tm\t") + "3\t0\t1e306\t1\t1\t1\t1\t1\n",
        "space_separated.trc": trc_ok.replace("\t", " "),
        "crlf.trc": trc_ok.replace("\n", "\r\n"),
    }
    os.makedirs(os.path.join(HERE, "trc"), exist_ok=True)
    for name, text in trc_cases.items():
        with open(os.path.join(HERE, "trc", name), "w", newline="") as f:
            f.write(text)

    # CSV: the layout write_csv writes, then each way of breaking it the reader must name.
    csv_ok = ("frame,time_s,A_x,A_y,A_z,\"B,1_x\",\"B,1_y\",\"B,1_z\"\n"
              "1,0,1.5,-2,3,,,\n"
              "2,0.01,1,2,3,4,5,6\n"
              "3,0.02,,,,1e-07,123456.75,-0\n")
    csv_cases = {
        "valid_small.csv": csv_ok,
        "zero_length.csv": "",
        "header_only.csv": csv_ok.split("\n")[0] + "\n",
        "crlf.csv": csv_ok.replace("\n", "\r\n"),
        "quoted_line_break.csv": "frame,time_s,\"a\nb_x\",\"a\nb_y\",\"a\nb_z\"\n1,,1,2,3\n",
        "ragged_row.csv": csv_ok + "4,0.03,1,2\n",
        "non_numeric.csv": csv_ok + "4,0.03,1,two,3,4,5,6\n",
        "time_backwards.csv": csv_ok + "4,0.015,1,2,3,4,5,6\n",
        "frame_gap.csv": csv_ok + "9,0.03,1,2,3,4,5,6\n",
        "partial_marker.csv": csv_ok + "4,0.03,1,,3,4,5,6\n",
        "unterminated_quote.csv": csv_ok + "4,0.03,\"1,2,3\n",
        "nan_and_inf.csv": csv_ok + "4,0.03,nan,nan,nan,inf,1,1\n",
        "fixed_decimals.csv": "frame,time_s,A_x,A_y,A_z\n" + "".join(
            f"{f + 1},{f / 240:.6f},{f * 0.125:.3f},2.000,3.000\n" for f in range(12)),
        "uneven_times.csv": "frame,time_s,A_x,A_y,A_z\n1,0,1,2,3\n2,0.01,1,2,3\n3,0.5,1,2,3\n",
        "tiny_time_steps.csv": "frame,time_s,A_x,A_y,A_z\n1,0,1,2,3\n2,4e-324,1,2,3\n",
        "huge_frame_number.csv": "frame,time_s,A_x,A_y,A_z\n9007199254740991,0,1,2,3\n",
    }
    os.makedirs(os.path.join(HERE, "csv"), exist_ok=True)
    for name, text in csv_cases.items():
        with open(os.path.join(HERE, "csv", name), "w", newline="") as f:
            f.write(text)


if __name__ == "__main__":
    main()
