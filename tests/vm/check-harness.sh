#!/bin/bash
# The guest runner must fail on what a test cannot report itself: a kernel
# panic and a hang. check-harness.sh GUEST_DIR boots the guest twice with its
# /init replaced (a later archive in the initrd overrides the earlier one's
# files): once crashing the kernel through sysrq, once sleeping for ever.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
guest=${1:?usage: check-harness.sh GUEST_DIR}
command -v qemu-system-x86_64 >/dev/null || { bash "$here/run-guest.sh" "$guest" x 1; exit $?; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
probe=$(dirname "$(readlink -f "$guest")")/kvm-probe
[ -f "$probe" ] && cp "$probe" "$work/"

boot_with_init() {  # NAME SCRIPT SECONDS -> run-guest's output in $work/NAME.log, its status echoed
  local dir=$work/$1
  mkdir -p "$dir/root"
  ln -s "$(readlink -f "$guest/vmlinux")" "$dir/vmlinux"
  cp "$guest/kernel-version" "$dir/"
  printf '#!/bin/busybox sh\n/bin/busybox --install -s /bin\nmount -t proc proc /proc\nmount -t sysfs sys /sys\nmount -t devtmpfs dev /dev\n%s\n' "$2" >"$dir/root/init"
  chmod 755 "$dir/root/init"
  cp "$guest/initrd" "$dir/initrd"
  truncate -s %4 "$dir/initrd"
  (cd "$dir/root" && echo init | cpio -o -H newc --quiet) >>"$dir/initrd"
  local rc=0
  bash "$here/run-guest.sh" "$dir" "x" "$3" >"$work/$1.log" 2>&1 || rc=$?
  echo "$rc"
}

rc=$(boot_with_init panic 'modprobe pvpanic-pci; echo c >/proc/sysrq-trigger' 60)
grep -q 'FAILED: kernel panic' "$work/panic.log" && [ "$rc" = 1 ] ||
  { tail -20 "$work/panic.log"; echo "check-harness: a kernel panic was not reported as one (rc $rc)" >&2; exit 1; }
echo "check-harness: a kernel panic fails the run: ok"

rc=$(boot_with_init hang 'echo IMUFUSE-VM-BEGIN; sleep 1000' 15)
grep -q 'FAILED: the guest hung' "$work/hang.log" && [ "$rc" = 1 ] ||
  { tail -20 "$work/hang.log"; echo "check-harness: a hang was not reported as one (rc $rc)" >&2; exit 1; }
echo "check-harness: a hang fails the run: ok"
