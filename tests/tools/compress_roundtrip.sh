#!/usr/bin/env bash
# Every corpus recording through `knotstream compress` (which writes the file with the daemon's
# session pipeline, reads it back through the client's sample decoder and exits 3 on any sample
# outside the bound) and `knotstream decode` to each output format.
set -euo pipefail
tool=$1 corpus=$2 bundled=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

files=("$bundled")
if [[ -d $corpus ]]; then
  files+=("$corpus"/*.c3d "$corpus"/*.trc)
elif [[ ${CI:-} == true ]]; then
  echo "corpus not found at $corpus (CI must have ../shared/data/mocap)" >&2
  exit 1
else
  echo "corpus not found at $corpus: only the bundled recording is checked"
fi

n=0
for f in "${files[@]}"; do
  for err in 1mm 5mm 20mm; do
    "$tool" compress "$f" -o "$work/out.ksr" --err "$err" --quiet
    n=$((n + 1))
  done
  "$tool" decode "$work/out.ksr" -o "$work/out.csv" --quiet
  "$tool" decode "$work/out.ksr" -o "$work/out.c3d" --quiet
  "$tool" decode "$work/out.ksr" -o "$work/out.trc" --quiet
  [[ -s $work/out.csv && -s $work/out.c3d && -s $work/out.trc ]]
done
echo "$n compress runs within the bound, ${#files[@]} recordings decoded to CSV, C3D and TRC"

# A violation must be reported: a mode without a file format is refused with a clear error.
if "$tool" compress "$bundled" -o "$work/x.ksr" --mode offline 2>"$work/err"; then
  echo "compress --mode offline should be refused" >&2; exit 1
fi
grep -q "no file format" "$work/err"
