#!/bin/bash
# run-one.sh FUZZER SEED_DIR ARTIFACT_DIR SECONDS: one bounded libFuzzer run.
# The committed seeds are read, never written: new inputs go to a scratch
# corpus. Exit 0 only when libFuzzer ran its time out without a finding.
set -euo pipefail
fuzzer=$1 seeds=$2 artifacts=$3 seconds=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$artifacts"
[ -n "$(ls -A "$seeds" 2>/dev/null)" ] || { echo "fuzz: no seeds in $seeds" >&2; exit 1; }
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "$work" "$seeds" 2>&1 | tail -25
rc=${PIPESTATUS[0]}
if [ "$rc" != 0 ]; then
  echo "fuzz: $(basename "$fuzzer") found a failure (exit $rc); input kept in $artifacts" >&2
  exit 1
fi
echo "fuzz: $(basename "$fuzzer"): ${seconds}s, no finding"
