#!/usr/bin/env bash
# What the files a user gets cost (docs/protocol.md §9.9): every corpus recording through
# `knotstream compress`, then `knotstream info --json`; prints the sum of raw float32 bytes (xyz
# and analog) over the sum of file sizes (the ratio) and the xyz over the knot payloads (the
# payload ratio), from info's "ratio"; the points' own ratio (xyz over the file without its
# analog and parameter records), and the bytes of each record type, summed.
#   bench/protocol/corpus_file_bytes.sh [-k KNOTSTREAM] [-c CORPUS_DIR] ERRLIM [compress options...]
#   e.g. bench/protocol/corpus_file_bytes.sh 2cm
#        bench/protocol/corpus_file_bytes.sh 2cm --file-version 1 --sync-interval 1s
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
tool=$repo/build/release/tools/knotstream
corpus=${KNOTSTREAM_CORPUS_DIR:-$repo/../shared/data/mocap}
while (($#)); do
  case $1 in
    -k) tool=$2; shift 2 ;;
    -c) corpus=$2; shift 2 ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
(($#)) || { sed -n '2,7p' "$0"; exit 2; }
err=$1; shift
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The 22 distinct recordings: every .c3d, one of the six Eb015* encodings of the same trial.
for f in "$corpus"/*.c3d; do
  n=$(basename "$f")
  [[ $n == Eb015* && $n != Eb015pr.c3d ]] && continue
  "$tool" compress "$f" -o "$work/out.ksr" --err "$err" -q "$@"
  "$tool" info "$work/out.ksr" --json > "$work/$n.json"
done
python3 - "$work" <<'PY'
import collections, glob, json, sys
by_type, raw, analog, payload, files = collections.Counter(), 0, 0, 0, 0
for path in sorted(glob.glob(sys.argv[1] + "/*.json")):
    d = json.load(open(path))
    x = d["details"]
    # info's ratio (docs/protocol.md §9.9): raw float32 xyz of the frame span x channels.
    r = d["ratio"]
    files += r["stored_bytes"]
    payload += r["payload_bytes"]
    raw += r["raw_bytes"]
    analog += r.get("analog_raw_bytes", 0)
    by_type.update(x["bytes_by_type"])
trial = sum(by_type.get(t, 0) for t in ("PARAMETERS", "ANALOG_SETUP", "ANALOG"))
print(f"ratio {(raw + analog) / files:.2f}x  payload {raw / payload:.2f}x  file/payload {files / payload:.3f}"
      f"  ({files} file bytes, {payload} payload bytes, {raw} raw xyz, {analog} raw analog)")
print(f"  points alone: {raw / (files - trial):.2f}x ({files - trial} bytes without the analog and parameter"
      f" records); analog {analog / max(1, by_type.get('ANALOG', 0)):.2f}x lossless")
for name, n in by_type.most_common():
    print(f"  {name:12s} {n:9d}  {100 * n / files:5.1f}%")
PY
