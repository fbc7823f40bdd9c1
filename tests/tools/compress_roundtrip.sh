#!/usr/bin/env bash
# Every corpus recording through `knotstream compress` (which writes the file — stream mode with
# the daemon's session pipeline, offline and sync modes with the offline file formats — reads it
# back through the client's sample decoder and exits 3 on any sample outside the bound) and
# `knotstream decode` to each output format, checked against the source with --reference.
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
  for mode in offline sync; do
    "$tool" compress "$f" -o "$work/$mode.ksr" --err 5mm --mode "$mode" --quiet
    n=$((n + 1))
    # The decoder alone (not the encoder's own check) against the source: exit 3 if outside.
    "$tool" decode "$work/$mode.ksr" -o "$work/$mode.csv" --reference "$f" --quiet > "$work/check"
    grep -q " 0 violations, 0 validity mismatches" "$work/check"
  done
done
echo "$n compress runs within the bound (stream, offline, sync), ${#files[@]} recordings decoded to CSV, C3D and TRC"

# The offline file says what it is: its codec descriptor's spline kind.
"$tool" info "$work/offline.ksr" > "$work/info"
grep -q "natural_cubic_offline" "$work/info"
"$tool" info "$work/sync.ksr" > "$work/info"
grep -q "natural_cubic_sync" "$work/info"

# A recording checked against another source is reported, not passed.
last=${files[${#files[@]}-1]}
if [[ $last != "$bundled" ]] && "$tool" decode "$work/offline.ksr" -o "$work/x.csv" --reference "$bundled" --quiet 2>/dev/null; then
  echo "decode --reference with another recording should fail" >&2; exit 1
fi
