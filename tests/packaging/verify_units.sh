#!/bin/bash
# systemd-analyze verify --man=no on imufused.service and imufused.socket, in a
# temporary root laid out as the package installs them: the units in
# etc/systemd/system, the daemon at /usr/sbin/imufused (the built one), and
# the host's own units (sysinit.target, sockets.target, ...) beside them.
# Any message fails the test, not only a non-zero exit: verify reports an
# unknown key as a warning and still exits 0.
#   verify_units.sh SOURCE_DIR IMUFUSED_BINARY
set -euo pipefail
src=$1 bin=$2
root=$(mktemp -d "${TMPDIR:-/tmp}/imufuse-verify.XXXXXX")
trap 'rm -rf "$root"' EXIT

mkdir -p "$root/etc/systemd/system" "$root/lib/systemd" "$root/usr/sbin" "$root/bin"
cp -a /lib/systemd/system "$root/lib/systemd/"
cp "$bin" "$root/usr/sbin/imufused"
# ExecReload= runs /bin/sh (the shell's own kill): any executable stands in for it.
cp /bin/sh "$root/bin/sh" 2>/dev/null || cp "$(readlink -f /bin/sh)" "$root/bin/sh"

verify() {  # prints what systemd-analyze says; returns its status
  systemd-analyze verify --man=no --root="$root" imufused.socket imufused.service 2>&1
}

cp "$src/systemd/imufused.service" "$src/systemd/imufused.socket" "$root/etc/systemd/system/"
status=0
out=$(verify) || status=$?
if [ "$status" -ne 0 ] || [ -n "$out" ]; then
  printf 'systemd-analyze verify (exit %d):\n%s\n' "$status" "$out"
  echo "FAIL: the units do not verify cleanly"
  exit 1
fi
echo "systemd-analyze verify --man=no: imufused.socket and imufused.service clean"

# The check itself: a unit with an unknown key must be reported.
printf '[Service]\nNoSuchKeyForImufuse=1\n' >> "$root/etc/systemd/system/imufused.service"
out=$(verify) || true
if ! grep -q NoSuchKeyForImufuse <<<"$out"; then
  echo "FAIL: systemd-analyze verify did not report an unknown key; this test checks nothing"
  exit 1
fi
echo "(control: an unknown key is reported: ${out%%$'\n'*})"
