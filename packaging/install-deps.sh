#!/bin/sh
# Installs every package needed to build and test imufuse on Debian 12.
#   install-deps.sh          installs what is missing (idempotent: prints
#                            nothing and touches nothing when all are present)
#   install-deps.sh --build  prints the part that builds and tests the tree
#                            itself, the same on Debian 12 and 13 (the Debian
#                            13 tree of tests/debian/trixie_test.sh is made
#                            with it)
# The rest is for the host only: qemu-system-x86 … gcc-12 are for the guest
# of the real-kernel tests (tests/vm/): qemu, the guest's busybox, and what
# builds its two out-of-tree modules against the kernel headers that
# tests/vm/build-guest.sh downloads into the build tree; clang and its runtime
# build the libFuzzer targets (tests/fuzz/); debootstrap and systemd-container
# make and boot the containers of packaging.debs.nspawn and of the Debian 13
# build; gcc-arm-none-eabi and its newlib and libstdc++ build the portable
# cores and the LPC1768 firmware, and qemu-system-arm runs them on a Cortex-M3;
# eProsima Fast DDS and its type generator build the second, independent DDS
# subscriber of the ROS 2 tests (tests/dds/); ccache keeps run-all.sh's
# compilations between runs.
set -eu

BUILD_PACKAGES="
  cmake g++ make pkg-config git
  libeigen3-dev
  libboost-dev libboost-program-options-dev
  libtomlplusplus-dev nlohmann-json3-dev
  libgpiod-dev libsystemd-dev
  cyclonedds-dev cyclonedds-tools
  libgtest-dev libgmock-dev libbenchmark-dev
  libfreetype-dev libpng-dev fonts-dejavu-core
  sigrok-cli
  debhelper dpkg-dev build-essential fakeroot lintian systemd man-db
"
HOST_PACKAGES="
  qemu-system-x86 busybox-static cpio xz-utils kmod patch gcc-12
  clang libclang-rt-dev
  debootstrap systemd-container
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm
  libfastrtps-dev fastddsgen
  ccache
"
if [ "${1:-}" = --build ]; then
  echo $BUILD_PACKAGES
  exit 0
fi
PACKAGES="$BUILD_PACKAGES $HOST_PACKAGES"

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
