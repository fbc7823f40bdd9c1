#!/usr/bin/env bash
# Fuzz one libFuzzer target for a bounded time (the fuzz preset's `fuzz_run.<target>` tests).
#   run_fuzzer.sh FUZZER SECONDS REGRESSION_DIR WORK_CORPUS [SEED ...]
# WORK_CORPUS (in the build tree) keeps what the fuzzer found between runs; the seeds (files or
# folders; missing ones are ignored) and REGRESSION_DIR are read only. A crash, leak, timeout or
# out-of-memory input is copied into REGRESSION_DIR (commit it: the replay tests then run it
# under every compiler) and the run fails.
set -uo pipefail
fuzzer=$1 seconds=$2 regressions=$3 work=$4
shift 4
name=$(basename "$fuzzer")
# UBSan findings are crashes too (the fuzz preset does not build with -fno-sanitize-recover).
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
artifacts="$work.artifacts"
rm -rf "$artifacts"  # only this run's findings
mkdir -p "$work" "$artifacts"

seed_dirs=()
for s in "$@" "$regressions"; do
  if [[ -d $s ]]; then
    seed_dirs+=("$s")
  elif [[ -f $s ]]; then
    cp -f "$s" "$work/"  # libFuzzer takes folders as corpora: single seed files join the work corpus
  fi
done

# -rss_limit_mb: two fuzzers share a 2-core CI machine; -timeout: one input may take 10 s at most.
"$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$artifacts/" "$work" "${seed_dirs[@]}" 2>"$artifacts/$name.log"
rc=$?
tail -n 25 "$artifacts/$name.log"
if ((rc != 0)); then
  mkdir -p "$regressions"
  shopt -s nullglob
  for a in "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-*; do
    cp -f "$a" "$regressions/"
    echo "run_fuzzer: $name: kept $(basename "$a") in $regressions (commit it; it is replayed by fuzz_replay.$name)"
  done
  echo "run_fuzzer: $name failed (exit $rc); the fuzzer's output: $artifacts/$name.log" >&2
  exit 1
fi
echo "run_fuzzer: $name: ${seconds} s without a crash"
