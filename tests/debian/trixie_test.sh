#!/bin/bash
# Debian 13 (trixie): the project built and tested with trixie's compiler and
# libraries (GCC 14, Boost 1.83, toml++ 3.4, GoogleTest 1.16, libgpiod 2.2,
# systemd 257), and its packages built there:
#
#     trixie_test.sh OUT_DIR
#
# In a systemd-nspawn container (not booted: a plain process tree) on an
# overlay of the cached trixie tree (debian_root.sh, with the packages of
# `packaging/install-deps.sh --build`), the source bind-mounted read-only:
#   1. the Release build with warnings as errors, without the benchmarks;
#   2. ctest -L 'unit|drivers|integration|dds': the unit, driver, integration
#      and DDS tests, the latter against trixie's Cyclone DDS (its Fast DDS
#      one is reported skipped: Fast DDS is a Debian 12 host package here;
#      the sanitizer runs, the guest and the container tests stay on Debian 12);
#   3. packaging/build-deb.sh, and the daemon's package must depend on
#      libgpiod3 (the 2.x runtime), not libgpiod2, and on Cyclone DDS's
#      libddsc, and ship its units under
#      /usr/lib with Type=notify-reload;
#   4. then, outside, tests/packaging/nspawn_test.sh on those packages in a
#      booted trixie container (IMUFUSE_NSPAWN_SUITE=trixie);
#   5. and the guest of tests/vm with this build's guest tests: the v2 line
#      port on the real kernel's gpio-sim (IMUFUSE_VM_CACHE: the main build's
#      guest cache, for its kernel).
# OUT_DIR keeps the build tree, the .debs (OUT_DIR/debs) and the logs; a
# warm OUT_DIR rebuilds only what changed. JOBS sets the parallelism.
# Exit status: 0 when all passed; 77 when the tree cannot be had here (no
# root, a tool missing), which CI=true turns into a failure; 1 otherwise.
set -uo pipefail

src=$(cd "$(dirname "$0")/../.." && pwd)
[ $# -eq 1 ] || { echo "usage: $0 OUT_DIR" >&2; exit 64; }
mkdir -p "$1"
out=$(cd "$1" && pwd)
jobs=${JOBS:-$(nproc)}

say() { echo "trixie: $*" >&2; }
skip() {
  if [ "${CI:-}" = true ]; then say "$* (CI=true requires the Debian 13 run)"; exit 1; fi
  say "SKIPPED: $*"
  exit 77
}

# systemd.pc is in systemd-dev on Debian 13 (in systemd itself on 12);
# ccache keeps the compilations of earlier runs (below).
# shellcheck disable=SC2046
tree=$(bash "$src/tests/debian/debian_root.sh" trixie $(sh "$src/packaging/install-deps.sh" --build) systemd-dev ccache)
case $? in
  0) ;;
  77) skip "the trixie tree cannot be built here (above)" ;;
  *) say "debian_root.sh failed"; exit 1 ;;
esac
command -v systemd-nspawn >/dev/null || skip "no systemd-nspawn (packaging/install-deps.sh installs systemd-container)"

# What runs in the container. Its /tmp is its own; the build tree and the
# .debs are OUT_DIR's. Every compilation goes through ccache, its cache kept
# beside the tree (2 GB at most): a warm run, from any clone, recompiles
# only what changed. (Its objects' debug info may name another run's
# directories: these builds are tested, never shipped.)
ccache_dir=$(dirname "$tree")/ccache-trixie
mkdir -p "$ccache_dir"
cat > "$out/run.sh" <<EOF
set -eu
export CCACHE_DIR=/ccache CCACHE_MAXSIZE=2G CCACHE_NOHASHDIR=1
export CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache
cd /build
start=\$(date +%s)
step() { printf '\n== trixie: %s (%ds)\n' "\$*" "\$(( \$(date +%s) - start ))"; }
step "\$(. /etc/os-release && echo "\$PRETTY_NAME"), \$(g++ --version | head -n 1), libgpiod \$(pkg-config --modversion libgpiod)"
step "build (Release, warnings as errors)"
cmake -S /src -B /build/main -DCMAKE_BUILD_TYPE=Release -DIMUFUSE_WERROR=ON -DIMUFUSE_BUILD_BENCHMARKS=OFF >/build/cmake.log
grep -E 'libgpiod .*: the line port' /build/cmake.log || true
cmake --build /build/main -j $jobs
step "unit, driver, integration and DDS tests"
ctest --test-dir /build/main --output-on-failure -j $jobs -L 'unit|drivers|integration|dds'
step "packages"
git config --global --add safe.directory /src
JOBS=$jobs IMUFUSE_DEB_WORK=/tmp/imufuse-deb bash /src/packaging/build-deb.sh /build/debs
depends=\$(dpkg-deb -f /build/debs/imufused_*_amd64.deb Depends)
echo "imufused Depends: \$depends"
case "\$depends" in
  *libgpiod3*) ;;
  *) echo "trixie: FAIL: imufused does not depend on libgpiod3"; exit 1 ;;
esac
case "\$depends" in
  *libddsc*) ;;
  *) echo "trixie: FAIL: imufused does not depend on Cyclone DDS's libddsc"; exit 1 ;;
esac
# Debian 13's layout (units under /usr/lib) and systemd 257's reload.
dpkg-deb --fsys-tarfile /build/debs/imufused_*_amd64.deb | tar -xO ./usr/lib/systemd/system/imufused.service |
  grep -qx 'Type=notify-reload' || { echo "trixie: FAIL: no usr/lib/systemd/system/imufused.service with Type=notify-reload"; exit 1; }
echo "imufused.service: /usr/lib/systemd/system, Type=notify-reload"
step "done; ccache: \$(ccache --print-stats 2>/dev/null | awk -F'\t' '\$1 == "direct_cache_hit" || \$1 == "preprocessed_cache_hit" { h += \$2 } \$1 == "cache_miss" { m = \$2 } END { printf "%d hits, %d misses", h, m }')"
EOF

say "building and testing in $tree (overlay), output in $out"
systemd-nspawn --quiet --register=no --keep-unit --volatile=overlay -D "$tree" \
  --bind-ro="$src":/src --bind="$out":/build --bind="$ccache_dir":/ccache --setenv=CI="${CI:-}" --pipe \
  /bin/bash /build/run.sh
status=$?
[ $status -eq 0 ] || { say "FAILED in the container (exit $status)"; exit $status; }

# 4. The packages under a booted Debian 13 systemd: the container test of
#    Debian 12's packages, run on trixie's.
say "the packages under a booted trixie systemd (tests/packaging/nspawn_test.sh)"
IMUFUSE_NSPAWN_SUITE=trixie bash "$src/tests/packaging/nspawn_test.sh" "$out/debs" "$src" ||
  { say "FAILED: the container test of the trixie packages"; exit 1; }

# 5. The v2 line port on the real kernel: the guest of tests/vm (its cached
#    kernel, IMUFUSE_VM_CACHE) with this build's imufuse_vm_tests and its
#    libraries from the tree, the GpiodPort and BitBang groups on gpio-sim.
#    (The wire-slave program's test runs the host's build: it is no port test.)
vm_cache=${IMUFUSE_VM_CACHE:-}
if [ -z "$vm_cache" ] || ! ls -d "$vm_cache"/kernel-* >/dev/null 2>&1; then
  skip "no guest kernel cache (IMUFUSE_VM_CACHE=${vm_cache:-unset}; run-all.sh passes the main build's, after ctest -L vm built it)"
fi
IMUFUSE_VM_GUEST=guest-trixie bash "$src/tests/vm/build-guest.sh" "$vm_cache" \
  --from "$tree" trixie "$out/main/tests/vm/imufuse_vm_tests" || { say "FAILED: the trixie guest"; exit 1; }
for group in GpiodPort BitBang; do
  IMUFUSE_VM_RUN=trixie-imufuse_vm_tests bash "$src/tests/vm/run-guest.sh" "$vm_cache/guest-trixie" \
    "$group.*-BitBang.WireSlaveProgramAnswersAndPulsesDataReady" 170 >"$out/vm-$group.log" 2>&1 ||
    { tail -n 40 "$out/vm-$group.log" >&2; say "FAILED: vm.$group on the v2 port ($out/vm-$group.log)"; exit 1; }
  grep -E '^\[  PASSED  \]|ioctls  ' "$out/vm-$group.log" | sed "s/^/trixie: vm.$group: /" >&2
done
say "passed"
