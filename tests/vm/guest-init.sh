#!/bin/busybox sh
# /init of the test guest (tests/vm/build-guest.sh packs it). It runs one
# group of imufuse_vm_tests as root, prints a result line on the console and
# leaves through isa-debug-exit, so run-guest.sh gets the result from both
# qemu's exit status and the console. Kernel command line:
#   imufuse.filter=GTEST_FILTER   which tests (default: all)
#   imufuse.run=PROGRAM           which test program (default imufuse_vm_tests;
#                                 trixie-imufuse_vm_tests: the Debian 13 build)
/bin/busybox --install -s /bin
export PATH=/imufuse/bin:/bin HOME=/tmp IMUFUSE_VM=1 IMUFUSE_BIN_DIR=/imufuse/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
mount -t tmpfs run /run
mkdir -p /dev/pts /dev/shm && mount -t devpts pts /dev/pts && mount -t tmpfs shm /dev/shm
modprobe configfs && mount -t configfs configfs /sys/kernel/config
mount -t tracefs tracefs /sys/kernel/tracing 2>/dev/null
mount -t debugfs debugfs /sys/kernel/debug 2>/dev/null
# pvpanic first: a panic from here on ends qemu at once with a failure.
modprobe pvpanic-pci
modprobe i2c-dev
ip link set lo up 2>/dev/null

filter='*'
run=imufuse_vm_tests
for word in $(cat /proc/cmdline); do
  case $word in
    imufuse.filter=*) filter=${word#imufuse.filter=} ;;
    imufuse.run=*) run=${word#imufuse.run=} ;;
  esac
done

# isa-debug-exit at port 0xf4: qemu exits with (value << 1) | 1. 0x10 passed
# (33), 0x11 failed (35); a panic (pvpanic) exits 1, a hang meets the timeout.
leave() {
  printf "\\$(printf %03o "$1")" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
  poweroff -f
}

cd /tmp || leave 17
echo "IMUFUSE-VM-BEGIN $(uname -r) run=$run filter=$filter"
"$run" --gtest_filter="$filter" --gtest_color=no
rc=$?
echo "IMUFUSE-VM-END rc=$rc"
if [ "$rc" = 0 ]; then leave 16; else leave 17; fi
