#!/usr/bin/env bash
# The end-to-end benchmark's driver (docs/performance.md): runs e2e_bench for each scenario named,
# each into its own folder with result.json, latency.svg, resources.svg and the daemon's log,
# labelled with the machine, the commit and the load, and prints one Markdown table row per run.
#   bench/e2e/run_e2e.sh [-b BUILD_DIR] [-o OUT_DIR] [-d SECONDS] [SCENARIO...] [-- E2E_BENCH_ARGS...]
# Defaults: build/release, BUILD_DIR/e2e-out, 20 s (stalled: 45 s, so that the stall is detected),
# scenarios gait stress stalled. First, 10 s of loopback_floor: this machine's own scheduling and
# loopback latency in the stress scenario's shape, with no knotstream code (the floor under the
# "to receipt" figures), into OUT_DIR/floor-STAMP.txt.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
build=$repo/build/release
out=""
duration=""
scenarios=()
extra=()
while (($#)); do
  case $1 in
    -b) build=$2; shift 2 ;;
    -o) out=$2; shift 2 ;;
    -d) duration=$2; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) scenarios+=("$1"); shift ;;
  esac
done
((${#scenarios[@]})) || scenarios=(gait stress stalled)
bench=$build/bench/e2e/e2e_bench
[[ -n $out ]] || out=$build/e2e-out
[[ -x $bench ]] || { echo "run_e2e: $bench not found; build the target e2e_bench" >&2; exit 1; }

model=$(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1)
cpus=$(nproc)
commit=$(git -C "$repo" rev-parse --short HEAD 2>/dev/null || echo unknown)
dirty=$(git -C "$repo" status --porcelain 2>/dev/null | grep -qv '^??' && echo "+local changes" || true)
stamp=$(date -u +%Y%m%dT%H%M%SZ)
echo "machine: $model, nproc $cpus; commit $commit$dirty; $(uptime)"
echo
floor=$build/bench/e2e/loopback_floor
if [[ -x $floor ]]; then
  mkdir -p "$out"
  "$floor" --duration 10 >"$out/floor-$stamp.txt" 2>&1 || true
  echo "platform floor (loopback_floor: 32 connections, 180 B to each every 10th 1 ms tick, no knotstream code):"
  sed -n 's/^  /  /p' "$out/floor-$stamp.txt"
  echo
fi
echo "| scenario | rate × markers × clients | hold p50 / p99 ms | proc+transport to decoded p50 / p99 / p99.9 / max ms | … to receipt p50 / p99 ms | daemon CPU % of a core | bench CPU % | daemon RSS MiB begin→end | wire B/s per client (ratio to float32) | frames dropped | records skipped | violations | load avg (1 min) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
status=0
for s in "${scenarios[@]}"; do
  d=$duration
  [[ -n $d ]] || { [[ $s == stalled ]] && d=45 || d=20; }
  dir=$out/$s-$stamp
  mkdir -p "$dir"
  if ! "$bench" --scenario "$s" --duration "$d" --out "$dir" --check \
       --label "commit=$commit$dirty" --label "cpu=$model" --label "nproc=$cpus" --label "uptime=$(uptime)" \
       "${extra[@]}" >"$dir/summary.txt" 2>&1; then
    status=1
  fi
  row=$(grep '^| ' "$dir/summary.txt" | tail -1 || true)
  [[ -n $row ]] || row="| $s | failed: see $dir/summary.txt | | | | | | | | | | | |"
  echo "$row"
done
echo
echo "results: $out/*-$stamp/ (result.json, latency.svg, resources.svg, knotstreamd.log, summary.txt)"
exit $status
