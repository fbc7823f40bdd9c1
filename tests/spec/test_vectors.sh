#!/bin/sh
# Make the test vectors of docs/test-vectors/ (README.md there) and compare them with the stored
# ones (check), or store them (write: only for a deliberate change, like the golden vectors).
#   test_vectors.sh check|write KNOTSTREAM CODEC_VECTORS GOLDEN_DIR VECTORS_DIR WORK_DIR
set -eu
mode=$1 tool=$2 gen=$3 golden=$4 vectors=$5 work=$6
rm -rf "$work" && mkdir -p "$work"
out=$work
[ "$mode" = write ] && out=$vectors

# The codec vectors' expected decode and the recordings' input.
"$gen" "$golden" "$out"
# The recordings: `knotstream compress` of that input (file version 2 and codec version 3, the defaults;
# and both version 1), then their decode by `knotstream decode`.
"$tool" compress "$out/stream-input.trc" -o "$out/stream-v2.ksr" --err 1mm --sync-interval 1s -q
"$tool" compress "$out/stream-input.trc" -o "$out/stream-v1.ksr" --err 1mm --sync-interval 1s -q \
  --file-version 1 --codec-version 1
# The offline file formats (spline kinds 2 and 3) of the same input.
for m in offline sync; do "$tool" compress "$out/stream-input.trc" -o "$out/$m.ksr" --err 1mm --mode $m -q; done
for f in stream-v1 stream-v2 offline sync; do "$tool" decode "$out/$f.ksr" -o "$out/$f.csv" -q; done
[ "$mode" = write ] && exit 0

status=0
for f in codec-v1.csv codec-v2.csv codec-v2-batch2.csv codec-v3.csv codec-v3-noise.csv stream-input.trc stream-v1.ksr stream-v2.ksr stream-v1.csv \
         stream-v2.csv offline.ksr offline.csv sync.ksr sync.csv; do
  if ! cmp -s "$work/$f" "$vectors/$f"; then
    echo "docs/test-vectors/$f differs from what the code makes now ($work/$f)" >&2
    status=1
  fi
done
# The stored recordings decode to the stored CSV (not only the regenerated ones).
for f in stream-v1 stream-v2 offline sync; do
  "$tool" decode "$vectors/$f.ksr" -o "$work/stored-$f.csv" -q
  cmp "$work/stored-$f.csv" "$vectors/$f.csv" || status=1
done
[ $status = 0 ] && echo "docs/test-vectors: every vector is current"
exit $status
