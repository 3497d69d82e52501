#!/bin/bash
# The portable cores on the target's instruction set (issue 14): builds
# tests/m3 for a Cortex-M3 with Debian's arm-none-eabi toolchain, runs it
# under qemu-system-arm -M lm3s6965evb with semihosting (in a timeout; QEMU's
# exit status is the test's), and compares every "name value" line with the
# host build of the same vectors: equal within a relative 1e-9 (the two C
# libraries' libm may differ in the last bits of exp and sqrt).
#   run-m3-vectors.sh HOST_VECTORS BUILD_DIR
# Without the toolchain or QEMU: skipped (exit 77) with the reason, except in
# CI, where that is a failure.
set -uo pipefail
host=$1 dir=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
missing=""
command -v arm-none-eabi-g++ >/dev/null || missing="gcc-arm-none-eabi"
command -v qemu-system-arm >/dev/null || missing="$missing qemu-system-arm"
if [ -n "$missing" ]; then
  if [ -n "${CI:-}" ]; then
    echo "m3.vectors: not installed: $missing (packaging/install-deps.sh installs them)" >&2
    exit 1
  fi
  echo "m3.vectors: SKIPPED: not installed: $missing" >&2
  exit 77
fi
set -e
cmake -S "$root/tests/m3" -B "$dir" -DCMAKE_TOOLCHAIN_FILE="$root/drivers/lpc1768/cmake/arm-none-eabi.cmake" \
  -DIMUFUSE_WERROR=ON >/dev/null
cmake --build "$dir" >/dev/null
set +e
# Semihosting writes go to QEMU's stderr, among its own messages: the
# vectors are the "name value" lines.
# -icount shift=0: one nanosecond of virtual time an instruction, so the
# M3's m3_* figures are instruction counts.
timeout 60 qemu-system-arm -M lm3s6965evb -nographic -monitor none -serial none -icount shift=0 \
  -semihosting-config enable=on,target=native -kernel "$dir/m3_vectors.elf" >"$dir/qemu.log" 2>&1
m3_status=$?
grep -E '^[a-z0-9_]+ [-+0-9.e]+$' "$dir/qemu.log" >"$dir/m3.out" || true
"$host" >"$dir/host.out"
host_status=$?
set -e
echo "M3 (QEMU, exit $m3_status):"; cat "$dir/qemu.log"
[ "$m3_status" -eq 124 ] && { echo "m3.vectors: QEMU timed out after 60 s" >&2; exit 1; }
[ "$host_status" -eq 0 ] || { echo "m3.vectors: the host build of the vectors failed ($host_status)" >&2; exit 1; }
[ "$m3_status" -eq 0 ] || { echo "m3.vectors: the M3 build failed its own checks (QEMU exit $m3_status)" >&2; exit 1; }
awk 'NR == FNR { want[$1] = $2; order[++n] = $1; next }
     /^m3_/ { next }
     { got[$1] = $2 }
     END {
       bad = 0
       for (i = 1; i <= n; ++i) {
         k = order[i]
         if (!(k in got)) { print "missing on the M3: " k; bad = 1; continue }
         a = want[k] + 0; b = got[k] + 0; d = a - b; if (d < 0) d = -d
         m = a < 0 ? -a : a; if (m < 1e-3) m = 1e-3
         if (d > 1e-9 * m) { printf "%s: host %s, M3 %s\n", k, want[k], got[k]; bad = 1 }
       }
       if (length(got) != n) { print "the M3 printed other lines than the host"; bad = 1 }
       if (!bad) printf "m3.vectors: %d values, the M3 agrees with the host\n", n
       exit bad
     }' "$dir/host.out" "$dir/m3.out"
