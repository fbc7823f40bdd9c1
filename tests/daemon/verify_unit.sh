#!/usr/bin/env bash
# systemd-analyze verify on the shipped unit, with ExecStart pointed at the binary just built.
# verify exits 0 on many problems (it only warns), so any message at all is a failure.
set -euo pipefail
unit=$1 daemon=$2
if ! command -v systemd-analyze >/dev/null; then
  echo "systemd-analyze not installed (Debian package systemd)" >&2
  exit 1
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed "s|/usr/bin/knotstreamd|$daemon|" "$unit" > "$work/knotstreamd.service"
grep -q "^ExecStart=$daemon " "$work/knotstreamd.service"
set +e
out=$(SYSTEMD_LOG_LEVEL=notice systemd-analyze verify "$work/knotstreamd.service" 2>&1)
rc=$?
set -e
if [[ $rc -ne 0 || -n $out ]]; then
  printf 'systemd-analyze verify: exit %d\n%s\n' "$rc" "$out" >&2
  exit 1
fi
echo "knotstreamd.service verified"
