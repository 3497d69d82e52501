#!/bin/sh
# Installs every package needed to build and test imufuse on Debian 12.
# qemu-system-x86 … gcc-12 are for the guest of the real-kernel tests (tests/vm/):
# qemu, the guest's busybox, and what builds its two out-of-tree modules against
# the kernel headers that tests/vm/build-guest.sh downloads into the build tree;
# clang and its runtime build the libFuzzer targets (tests/fuzz/); debootstrap
# and systemd-container make and boot the container of packaging.debs.nspawn;
# gcc-arm-none-eabi and its newlib and libstdc++ build the portable cores and the
# LPC1768 firmware, and qemu-system-arm runs them on a Cortex-M3.
# Idempotent: prints nothing and touches nothing when all are present.
set -eu

PACKAGES="
  cmake g++ make pkg-config git
  libeigen3-dev
  libboost-dev libboost-program-options-dev
  libtomlplusplus-dev nlohmann-json3-dev
  libgpiod-dev libsystemd-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfreetype-dev libpng-dev fonts-dejavu-core
  sigrok-cli
  debhelper dpkg-dev build-essential fakeroot lintian systemd man-db
  qemu-system-x86 busybox-static cpio xz-utils kmod patch gcc-12
  clang libclang-rt-dev
  debootstrap systemd-container
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm
"

missing=""
for p in $PACKAGES; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $p"
  fi
done
[ -z "$missing" ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi
echo "install-deps: installing:$missing" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get -o DPkg::Lock::Timeout=600 update -qq >/dev/null
# shellcheck disable=SC2086
$SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends $missing >/dev/null
