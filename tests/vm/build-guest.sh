#!/bin/bash
# Builds the guest that runs imufuse's hardware paths against the real Linux
# kernel (issue 11): Debian's own kernel, its i2c-dev, i2c-stub, IIO and
# inv_mpu6050 modules, and two modules built here out of tree (gpio-sim, which
# Debian does not build, and imufuse_i2c_stub, which speaks plain I2C).
#
#   build-guest.sh OUT_DIR BINARY... [--from ROOT NAME BINARY...]
#
# After --from, the BINARYs were built in another Debian tree ROOT (the
# trixie tree of tests/debian/trixie_test.sh): they go to /imufuse/NAME/bin
# with the libraries ROOT's own dynamic loader lists for them, and its
# loader, in /imufuse/NAME/lib, beside this host's and never mixed with
# them; /imufuse/bin/NAME-BINARY runs one through that loader.
# IMUFUSE_VM_GUEST names OUT_DIR's guest directory (default "guest"), so that
# such a guest does not replace the host's.
#
# OUT_DIR/kernel-<abi>_<version>/ caches the kernel and its modules, keyed on
# the exact package version: a new kernel in the archive builds a new one, a
# warm cache costs nothing. OUT_DIR/guest/ gets, every time, what the runner
# boots: vmlinux and initrd (the cached base archive followed by one with the
# BINARYs, stripped, and the shared libraries ldd lists for them).
# Nothing is installed on the host; the tools come from packaging/install-deps.sh.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
out=${1:?usage: build-guest.sh OUT_DIR BINARY...}
shift
mkdir -p "$out"
out=$(cd "$out" && pwd)

say() { printf 'vm: %s\n' "$*" >&2; }
die() { printf 'vm: error: %s\n' "$*" >&2; exit 1; }

# A missing tool skips (exit 77) outside CI; under CI=true the guest must be built.
missing() {
  [ "${CI:-}" = true ] && die "$1 (CI=true requires the guest tests)"
  printf 'vm: SKIPPED: %s\n' "$1" >&2
  exit 77
}
PATH=$PATH:/sbin:/usr/sbin
for tool in apt-get apt-cache dpkg-deb xz cpio gzip make patch depmod modinfo busybox strip ldd gcc-12; do
  command -v "$tool" >/dev/null || missing "$tool not found (packaging/install-deps.sh installs it)"
done
busybox_bin=$(command -v busybox)
ldd "$busybox_bin" >/dev/null 2>&1 && missing "$busybox_bin is dynamically linked: install busybox-static"

# --- the kernel: Debian bookworm's current linux-image-*-amd64 -----------------
kernel_pkg() { apt-cache depends linux-image-amd64 2>/dev/null | sed -n 's/^ *Depends: \(linux-image-[0-9].*-amd64\)$/\1/p' | head -1; }
image=$(kernel_pkg)
if [ -z "$image" ]; then
  say "no kernel in the package lists; running apt-get update"
  apt-get -o DPkg::Lock::Timeout=600 update -qq >/dev/null
  image=$(kernel_pkg)
fi
[ -n "$image" ] || die "apt-cache depends linux-image-amd64 names no kernel package"
abi=${image#linux-image-}                    # 6.1.0-58-amd64
version=$(apt-cache policy "$image" | sed -n 's/^ *Candidate: //p')
[ -n "$version" ] && [ "$version" != "(none)" ] || die "no candidate version for $image"
series=$(echo "$abi" | sed 's/^\([0-9]*\.[0-9]*\).*/\1/')   # 6.1
common=${abi%-amd64}-common
kdir=$out/kernel-${abi}_$version
mods_src=$here/modules
mods_hash=$(cat "$mods_src"/* | sha256sum | cut -c1-12)

fetch_kernel() {
  local dl=$kdir/download
  rm -rf "$kdir.partial"
  mkdir -p "$kdir.partial/download"
  dl=$kdir.partial/download
  say "downloading $image $version, its headers, kbuild and source"
  (cd "$dl" && apt-get -o DPkg::Lock::Timeout=600 download -q \
      "$image=$version" "linux-headers-$abi=$version" "linux-headers-$common=$version" \
      "linux-kbuild-$series=$version" "linux-source-$series=$version" >/dev/null 2>"$dl/apt.log") ||
    { apt-get -o DPkg::Lock::Timeout=600 update -qq >/dev/null &&
      (cd "$dl" && apt-get -o DPkg::Lock::Timeout=600 download -q \
         "$image=$version" "linux-headers-$abi=$version" "linux-headers-$common=$version" \
         "linux-kbuild-$series=$version" "linux-source-$series=$version" >/dev/null 2>"$dl/apt.log"); } ||
    die "apt-get download failed: $(tail -3 "$dl/apt.log")"
  local root=$kdir.partial/root
  for deb in "$dl"/*.deb; do dpkg-deb -x "$deb" "$root"; done
  # The headers' Makefile includes the common tree by its installed path.
  sed -i "s|/usr/src/|$kdir/root/usr/src/|" "$root/usr/src/linux-headers-$abi/Makefile"

  # Debian's bzImage holds the kernel as one XZ stream; its uncompressed ELF
  # boots through the PVH entry in 2-3 s under TCG, against 5-9 s for the bzImage.
  local vmlinuz=$root/boot/vmlinuz-$abi offset
  offset=$(grep -abo $'\xfd7zXZ\x00' "$vmlinuz" | head -1 | cut -d: -f1)
  [ -n "$offset" ] || die "no XZ stream in $vmlinuz"
  tail -c +"$((offset + 1))" "$vmlinuz" | xz -dc >"$kdir.partial/vmlinux" 2>/dev/null || true
  [ "$(head -c 4 "$kdir.partial/vmlinux" | od -An -c | tr -d ' ')" = '177ELF' ] || die "no ELF kernel in $vmlinuz"

  # Only what the out-of-tree modules need from the kernel source.
  local src=$kdir.partial/src
  mkdir -p "$src"
  tar -xJf "$root/usr/src/linux-source-$series.tar.xz" -C "$src" --strip-components=1 \
    "linux-source-$series/drivers/gpio/gpio-sim.c" "linux-source-$series/drivers/gpio/gpiolib.h" \
    "linux-source-$series/kernel/irq/irq_sim.c"
  rm -f "$dl"/*.deb "$root/usr/src/linux-source-$series.tar.xz"
  mv "$kdir.partial" "$kdir"
  # The sed above named the final path; the move made it true.
}
[ -f "$kdir/vmlinux" ] || fetch_kernel

# --- out-of-tree modules ---------------------------------------------------------
build_modules() {
  local b=$kdir/extra-$mods_hash.partial
  rm -rf "$b"
  mkdir -p "$b"
  cp "$mods_src"/Kbuild "$mods_src"/*.c "$b"/
  cp "$kdir/src/drivers/gpio/gpio-sim.c" "$b/gpio-sim-src.c"
  cp "$kdir/src/drivers/gpio/gpiolib.h" "$kdir/src/kernel/irq/irq_sim.c" "$b"/
  local p
  for p in "$mods_src"/*.patch; do
    (cd "$b" && patch -s -p1 <"$p") || die "$(basename "$p") does not apply to $abi"
  done
  say "building gpio-sim and imufuse_i2c_stub for $abi"
  make -s -C "$kdir/root/usr/src/linux-headers-$abi" M="$b" modules >"$b/build.log" 2>&1 ||
    die "module build failed: $(tail -20 "$b/build.log")"
  grep -q 'undefined!' "$b/build.log" && die "module build: $(grep 'undefined!' "$b/build.log")"
  mv "$b" "$kdir/extra-$mods_hash"
}
[ -f "$kdir/extra-$mods_hash/gpio-sim.ko" ] || build_modules

# --- the base archive: busybox, init, modules ---------------------------------------
# Debian's modules this guest needs; their dependencies are added from modinfo.
want="configfs i2c-dev i2c-stub industrialio inv-mpu6050-i2c pvpanic-pci"
base=$kdir/base-$mods_hash-$(sha256sum "$here/guest-init.sh" | cut -c1-12).cpio.gz
build_base() {
  local r=$kdir/base.partial moddir
  rm -rf "$r"
  moddir=$r/lib/modules/$abi
  mkdir -p "$r"/{bin,dev,proc,sys,tmp,run,etc,lib64} "$moddir/extra"
  cp "$busybox_bin" "$r/bin/busybox"
  cp "$here/guest-init.sh" "$r/init"
  chmod 755 "$r/init"
  local tree=$kdir/root/lib/modules/$abi queue=$want seen="" m f dep
  while [ -n "$queue" ]; do
    set -- $queue
    m=$1
    shift
    queue=$*
    case " $seen " in *" $m "*) continue ;; esac
    seen="$seen $m"
    f=$(find "$tree/kernel" -name "$m.ko" -o -name "$(echo "$m" | tr _ -).ko" -o -name "$(echo "$m" | tr - _).ko" | head -1)
    [ -n "$f" ] || die "module $m not found in $image"
    mkdir -p "$moddir/$(dirname "${f#"$tree"/}")"
    cp "$f" "$moddir/${f#"$tree"/}"
    for dep in $(modinfo -F depends "$f" | tr , ' '); do queue="$queue $dep"; done
  done
  cp "$kdir/extra-$mods_hash"/*.ko "$moddir/extra/"
  cp "$tree/modules.builtin" "$tree/modules.order" "$moddir/" 2>/dev/null || true
  [ -f "$tree/modules.builtin.modinfo" ] && cp "$tree/modules.builtin.modinfo" "$moddir/"
  depmod -b "$r" "$abi"
  (cd "$r" && find . | LC_ALL=C sort | cpio -o -H newc --quiet | gzip -1) >"$base.tmp"
  mv "$base.tmp" "$base"
  rm -rf "$r"
}
[ -f "$base" ] || build_base

# --- this build's binaries and their libraries --------------------------------------
guest=$out/${IMUFUSE_VM_GUEST:-guest}
rm -rf "$guest.partial"
mkdir -p "$guest.partial/bin-root/imufuse/bin"
bins=$guest.partial/bin-root
host_bins=() from_root="" from_name="" from_bins=()
while [ $# -gt 0 ]; do
  if [ "$1" = --from ]; then
    [ $# -ge 3 ] || die "--from needs ROOT NAME BINARY..."
    from_root=$2 from_name=$3
    shift 3
    from_bins=("$@")
    break
  fi
  host_bins+=("$1")
  shift
done
for b in "${host_bins[@]}"; do
  [ -x "$b" ] || die "$b is not an executable (build it first)"
  strip --strip-debug -o "$bins/imufuse/bin/$(basename "$b")" "$b"
  ldd "$b" | sed -n 's/.*=> \(\/[^ ]*\).*/\1/p; s/^\s*\(\/[^ ]*\) (.*/\1/p' | while read -r lib; do
    real=$(readlink -f "$lib")
    mkdir -p "$bins$(dirname "$lib")"
    [ -f "$bins$lib" ] || cp "$real" "$bins$lib"
  done
done
if [ -n "$from_root" ]; then
  loader=$from_root/lib64/ld-linux-x86-64.so.2
  libpath=$from_root/usr/lib/x86_64-linux-gnu:$from_root/lib/x86_64-linux-gnu
  [ -x "$loader" ] || die "no dynamic loader in $from_root"
  fdir=$bins/imufuse/$from_name
  mkdir -p "$fdir/bin" "$fdir/lib"
  cp "$(readlink -f "$loader")" "$fdir/lib/ld-linux-x86-64.so.2"
  for b in "${from_bins[@]}"; do
    [ -x "$b" ] || die "$b is not an executable (build it first)"
    name=$(basename "$b")
    strip --strip-debug -o "$fdir/bin/$name" "$b"
    # ROOT's loader resolves the libraries in ROOT, as the binary will see them.
    "$loader" --library-path "$libpath" --list "$b" | sed -n 's/.*=> \(\/[^ ]*\).*/\1/p' | while read -r lib; do
      [ -f "$fdir/lib/$(basename "$lib")" ] || cp "$(readlink -f "$lib")" "$fdir/lib/$(basename "$lib")"
    done
    printf '#!/bin/sh\nexec /imufuse/%s/lib/ld-linux-x86-64.so.2 --library-path /imufuse/%s/lib /imufuse/%s/bin/%s "$@"\n' \
      "$from_name" "$from_name" "$from_name" "$name" >"$bins/imufuse/bin/$from_name-$name"
    chmod +x "$bins/imufuse/bin/$from_name-$name"
  done
fi
# The project's own files the tests read in the guest.
mkdir -p "$bins/imufuse/etc"
cp "$here/../../etc/imufused.conf" "$bins/imufuse/etc/"
(cd "$bins" && find . | LC_ALL=C sort | cpio -o -H newc --quiet) >"$guest.partial/bin.cpio"
# The kernel reads the second archive only from a 4-byte boundary; it skips
# the zeros that pad the first one to it.
cp "$base" "$guest.partial/initrd"
truncate -s "%4" "$guest.partial/initrd"
cat "$guest.partial/bin.cpio" >>"$guest.partial/initrd"
rm -rf "$bins" "$guest.partial/bin.cpio"
cp "$kdir/vmlinux" "$guest.partial/vmlinux"
echo "$abi $version" >"$guest.partial/kernel-version"
rm -rf "$guest"
mv "$guest.partial" "$guest"
say "guest ready: $abi ($version), initrd $(du -h "$guest/initrd" | cut -f1)"
