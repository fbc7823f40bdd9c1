#!/usr/bin/env bash
# Input the codec cannot model (docs/resampling.md, "Input the codec cannot model"): makes the
# synthetic inputs (make_inputs.py), compresses each with `knotstream compress --err E` and prints
# the file's bytes less its DESCRIPTOR record over the samples stored plainly (plain_bytes.py).
#   bench/codec/worst_case/measure.sh [KNOTSTREAM] [ERRLIM_MM ...]     (default 0.01 0.1 1 5)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tool=${1:-$here/../../../build/release/tools/knotstream}
shift || true
bounds=("$@")
((${#bounds[@]})) || bounds=(0.01 0.1 1 5)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for kind in gauss uniform alternate one; do
  python3 "$here/make_inputs.py" "$kind" "$work/$kind.trc"
  "$tool" convert "$work/$kind.trc" "$work/$kind.csv" >/dev/null
  for e in "${bounds[@]}"; do
    "$tool" compress -q --err "${e}mm" "$work/$kind.trc" -o "$work/out.ksr"
    plain=$(python3 "$here/plain_bytes.py" "$work/$kind.csv" "$e")
    "$tool" info --json "$work/out.ksr" | python3 -c "
import json, sys
d = json.load(sys.stdin)['details']
size, desc = d['file_bytes'], d['bytes_by_type']['DESCRIPTOR']
print(f'$kind ${e} mm: file {size} B, DESCRIPTOR {desc} B, plain $plain B: (file - DESCRIPTOR) / plain = {(size - desc) / $plain:.3f}')"
  done
done
