#!/usr/bin/env bash
# systemd-analyze verify on a unit: verify_unit.sh UNIT [DAEMON]. With DAEMON, the unit's
# /usr/bin/knotstreamd is replaced by it first (tests/daemon/bad.service); without, the unit is
# verified as it is (the installed one, whose ExecStart is the installed daemon).
# verify exits 0 on many problems (it only warns), so any message at all is a failure.
# Exit 77 (ctest SKIP_RETURN_CODE) when systemd-analyze is not installed.
set -euo pipefail
unit=$1 daemon=${2:-}
if ! command -v systemd-analyze >/dev/null; then
  echo "skipped: systemd-analyze not installed (Debian package systemd, in scripts/setup)" >&2
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [[ -n $daemon ]]; then
  sed "s|/usr/bin/knotstreamd|$daemon|" "$unit" > "$work/knotstreamd.service"
  grep -q "^ExecStart=$daemon " "$work/knotstreamd.service"
  unit=$work/knotstreamd.service
fi
set +e
out=$(SYSTEMD_LOG_LEVEL=notice systemd-analyze verify "$unit" 2>&1)
rc=$?
set -e
if [[ $rc -ne 0 || -n $out ]]; then
  printf 'systemd-analyze verify %s: exit %d\n%s\n' "$unit" "$rc" "$out" >&2
  exit 1
fi
echo "$unit verified"
