#!/bin/bash
# The root tree of nspawn_test.sh: `debootstrap --variant=minbase SUITE`
# (IMUFUSE_NSPAWN_SUITE: bookworm by default, trixie for the Debian 13 run of
# tests/debian/trixie_test.sh) plus what boots it and what our packages need at run time, built once and
# kept in the cache by tests/debian/debian_root.sh:
#
#     nspawn_root.sh DEB_DIR      prints the tree's directory on stdout
#
# What goes in: minbase, systemd (PID 1 and systemctl; no dbus: systemctl
# talks to PID 1 on its private socket as root), and the Depends of the
# imufused and imufuse-tools .debs in DEB_DIR (read with dpkg-deb, versions
# dropped, the first of alternatives). Not our packages: nspawn_test.sh
# installs them into each run's copy. Exit status as debian_root.sh's.
set -uo pipefail

suite=${IMUFUSE_NSPAWN_SUITE:-bookworm}

say() { echo "nspawn_root: $*" >&2; }
die() { say "$*"; exit 1; }
[ $# -eq 1 ] || { echo "usage: $0 DEB_DIR" >&2; exit 64; }
debs=$1
command -v dpkg-deb >/dev/null 2>&1 || { say "no dpkg-deb"; exit 77; }

# --- the package list -----------------------------------------------------------------
deps() {  # the first alternative of each Depends entry, without versions or :arch
  dpkg-deb -f "$1" Depends | tr ',' '\n' | sed -e 's/|.*//' -e 's/(.*)//' -e 's/:.*//' -e 's/[[:space:]]//g' | sed '/^$/d'
}
extra="systemd"
for p in imufused imufuse-tools; do
  deb=$(ls "$debs/${p}_"*.deb 2>/dev/null | head -n 1)
  [ -n "$deb" ] || die "no $p .deb in $debs"
  extra="$extra $(deps "$deb" | tr '\n' ' ')" || die "dpkg-deb -f $deb Depends failed"
done
# shellcheck disable=SC2086
exec bash "$(dirname "$0")/../debian/debian_root.sh" "$suite" $extra

