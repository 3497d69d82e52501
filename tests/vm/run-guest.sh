#!/bin/bash
# Boots the guest that build-guest.sh made and runs one group of the guest
# tests in it: run-guest.sh GUEST_DIR GTEST_FILTER [SECONDS]. IMUFUSE_VM_RUN
# names another test program in the guest (trixie-imufuse_vm_tests).
#
# Passes only when qemu leaves through isa-debug-exit with the "passed" code
# AND the console shows the result line with rc=0: a test failure, a kernel
# panic (pvpanic), a hang (timeout) or a guest that stopped some other way all
# fail. Exit 77 (ctest's skip) only when qemu is missing outside CI; under
# CI=true the tests must run.
set -uo pipefail

guest=${1:?usage: run-guest.sh GUEST_DIR GTEST_FILTER [SECONDS]}
filter=${2:?usage: run-guest.sh GUEST_DIR GTEST_FILTER [SECONDS]}
seconds=${3:-150}

qemu=$(command -v qemu-system-x86_64 || true)
if [ -z "$qemu" ]; then
  if [ "${CI:-}" = true ]; then
    echo "vm: error: qemu-system-x86_64 not found, and CI=true requires the guest tests" >&2
    exit 1
  fi
  echo "vm: SKIPPED: qemu-system-x86_64 not found (packaging/install-deps.sh installs qemu-system-x86)" >&2
  exit 77
fi
[ -f "$guest/vmlinux" ] && [ -f "$guest/initrd" ] || { echo "vm: error: no guest in $guest (the vm.image test builds it)" >&2; exit 1; }

# KVM when it really works here (a nested /dev/kvm can exist and hang); the
# probe's answer is a fact of this host, kept beside the guest's directory so
# that a rebuilt guest does not probe again.
accel=tcg
probe=$(dirname "$(readlink -f "$guest")")/kvm-probe
if [ -w /dev/kvm ] && [ "${IMUFUSE_VM_ACCEL:-}" != tcg ]; then
  if [ ! -f "$probe" ]; then
    if timeout 15 "$qemu" -accel kvm -cpu host -m 256 -nographic -no-reboot -kernel "$guest/vmlinux" \
         -append "console=ttyS0 panic=-1 init=/nonexistent" -nodefaults -serial stdio 2>/dev/null |
       grep -q 'Kernel panic\|No working init'; then
      echo kvm >"$probe"
    else
      echo tcg >"$probe"
    fi
  fi
  accel=$(cat "$probe")
fi
cpu=max
[ "$accel" = kvm ] && cpu=host

log=$(mktemp)
trap 'rm -f "$log"' EXIT
start=$(date +%s)
timeout --foreground -k 5 "$seconds" "$qemu" -accel "$accel" -cpu "$cpu" -smp 2 -m 1024 \
  -nodefaults -nographic -no-reboot -serial stdio \
  -device isa-debug-exit,iobase=0xf4,iosize=0x04 -device pvpanic-pci -action panic=exit-failure \
  -kernel "$guest/vmlinux" -initrd "$guest/initrd" \
  -append "console=ttyS0 loglevel=4 panic=-1 oops=panic imufuse.filter=$filter imufuse.run=${IMUFUSE_VM_RUN:-imufuse_vm_tests}" </dev/null 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
elapsed=$(( $(date +%s) - start ))

result=$(sed -n 's/.*IMUFUSE-VM-END rc=\([0-9]*\).*/\1/p' "$log" | tail -1)
# A filter that selects nothing passes in gtest; here it is a failure.
ran=$(sed -n 's/^\[==========\] \([0-9]*\) tests\{0,1\} from .* ran\..*/\1/p' "$log" | tail -1)
if [ "$status" = 33 ] && [ "${ran:-0}" -eq 0 ]; then
  echo "vm: FAILED: no guest test matches '$filter'" >&2
  exit 1
fi
case "$status" in
  33) [ "$result" = 0 ] && { echo "vm: $ran tests passed in ${elapsed}s ($accel, $(cat "$guest/kernel-version"))"; exit 0; }
      echo "vm: error: qemu reported success but the console has no passing result line" >&2 ;;
  35) echo "vm: FAILED: the guest tests failed (rc=${result:-?}) after ${elapsed}s" >&2 ;;
  124|137) echo "vm: FAILED: the guest hung: no result within ${seconds}s" >&2 ;;
  1)  echo "vm: FAILED: kernel panic (pvpanic) after ${elapsed}s" >&2 ;;
  *)  echo "vm: FAILED: qemu exited $status without a result after ${elapsed}s" >&2 ;;
esac
exit 1
