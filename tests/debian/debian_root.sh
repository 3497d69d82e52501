#!/bin/bash
# A Debian tree for the tests, built once with debootstrap and kept in the
# cache:
#
#     debian_root.sh SUITE PACKAGE...      prints the tree's directory on stdout
#
# `debootstrap --variant=minbase SUITE`, then PACKAGEs installed in it. The bookworm
# tree that packaging.debs.nspawn boots (tests/packaging/nspawn_root.sh) and
# the trixie tree that Debian 13 is built and tested in (tests/debian/
# trixie_test.sh) are both made here.
#
# The tree lives in ${IMUFUSE_TEST_CACHE:-/var/cache/imufuse-tests}/root-SUITE-KEY,
# KEY a hash of everything that goes into it (suite, variant, package list,
# mirror, this script's format number), so a change of any of them builds a
# new tree and a warm run only looks it up. It is read-only to the tests:
# they mount an overlay on it. Building it holds a lock (flock), so two runs
# never build it at once, and happens in a temporary directory renamed into
# place at the end, so a run killed half way leaves no tree that looks done.
# Trees not used for 30 days are removed when a new one is built.
#
# The mirror is the host's own Debian mirror: the first "deb" source for
# SUITE in /etc/apt/sources.list.d/*.sources (deb822), *.list or
# /etc/apt/sources.list, else the first for the host's own release (a Debian
# mirror carries every suite); IMUFUSE_TEST_MIRROR overrides it. The tree has
# no apt sources: the tests install local .debs only. Needs root,
# debootstrap, systemd-nspawn, flock. Exit status: 0 with the path on stdout; 77 when a tool
# is missing (the caller decides whether that is a skip); 1 on any other
# failure.
set -uo pipefail

variant=minbase
format=3   # raise when what this script does to the tree changes
cache=${IMUFUSE_TEST_CACHE:-/var/cache/imufuse-tests}

say() { echo "debian_root: $*" >&2; }
die() { say "$*"; exit 1; }
[ $# -ge 1 ] || { echo "usage: $0 SUITE PACKAGE..." >&2; exit 64; }
suite=$1
shift
[ "$(id -u)" -eq 0 ] || { say "needs root (debootstrap)"; exit 77; }
for tool in debootstrap systemd-nspawn flock sha256sum; do
  command -v "$tool" >/dev/null 2>&1 || { say "no $tool (packaging/install-deps.sh installs it)"; exit 77; }
done

# --- the host's mirror --------------------------------------------------------------------
host_mirror() {  # SUITE
  local f suite=$1
  # deb822: a stanza is a paragraph; take Types: deb with the suite in Suites:.
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    awk -v suite="$suite" '
      function flush() {
        if (types ~ /(^| )deb( |$)/ && (" " suites " ") ~ (" " suite " ") && enabled != "no" && uris != "") {
          split(uris, u, " "); print u[1]; found = 1; exit
        }
        types = suites = uris = ""; enabled = "yes"
      }
      BEGIN { enabled = "yes" }
      /^[ \t]*#/ { next }
      /^[ \t]*$/ { flush(); next }
      { line = $0; sub(/^[ \t]+/, "", line) }
      tolower(line) ~ /^types:/   { sub(/^[^:]*:[ \t]*/, "", line); types = line }
      tolower(line) ~ /^suites:/  { sub(/^[^:]*:[ \t]*/, "", line); suites = line }
      tolower(line) ~ /^uris:/    { sub(/^[^:]*:[ \t]*/, "", line); uris = line }
      tolower(line) ~ /^enabled:/ { sub(/^[^:]*:[ \t]*/, "", line); enabled = tolower(line) }
      END { if (!found) flush() }
    ' "$f" | head -n 1
  done
  # One-line format: deb [options] URI SUITE COMPONENTS...
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$f" ] || continue
    sed -e 's/#.*//' -e 's/\[[^]]*\]//' "$f" | awk -v suite="$suite" '$1 == "deb" && $3 == suite { print $2; exit }'
  done
}
own=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
mirror=${IMUFUSE_TEST_MIRROR:-$( (host_mirror "$suite"; [ -n "$own" ] && host_mirror "$own") | head -n 1)}
[ -n "$mirror" ] || die "no deb source for $suite${own:+ or $own} in /etc/apt/sources.list{,.d/}: set IMUFUSE_TEST_MIRROR"

packages=$(printf '%s\n' "$@" | sed '/^$/d' | sort -u | tr '\n' ' ')
packages=${packages% }

key=$(printf 'format=%s\nsuite=%s\nvariant=%s\nmirror=%s\npackages=%s\n' \
        "$format" "$suite" "$variant" "$mirror" "$packages" | sha256sum | cut -c1-16)
tree=$cache/root-$suite-$key

mkdir -p "$cache" || die "cannot create $cache"
if [ -f "$tree/.imufuse-tree" ]; then
  touch "$tree.used"   # beside the tree, not in it: it may be an overlay's lower layer now
  echo "$tree"
  exit 0
fi

exec 9>"$cache/lock"
flock -w 900 9 || die "waited 15 min for $cache/lock (another run building the tree?)"
if [ -f "$tree/.imufuse-tree" ]; then  # built by the run we waited for
  touch "$tree.used"
  echo "$tree"
  exit 0
fi

# Trees of other keys not used for 30 days, and what killed builds left.
for old in "$cache"/root-*; do
  [ -d "$old" ] || continue
  if [ -z "$(find "$old.used" -mtime -30 2>/dev/null)" ] && [ -z "$(find "$old" -maxdepth 0 -mtime -30)" ]; then
    say "removing $old, unused for 30 days"
    rm -rf "$old" "$old.used"
  fi
done
rm -rf "$cache"/build.* 2>/dev/null

build=$(mktemp -d "$cache/build.XXXXXX") || die "mktemp in $cache"
trap 'rm -rf "$build"' EXIT
trap 'exit 1' INT TERM HUP
say "building the $suite $variant tree (once; cached as $tree)"
say "  packages beyond $variant: $packages"
start=$(date +%s)
if ! timeout 1200 debootstrap --variant="$variant" "$suite" "$build/root" "$mirror" >"$build/debootstrap.log" 2>&1; then
  tail -n 30 "$build/debootstrap.log" >&2
  die "debootstrap failed (its log's last lines above)"
fi
root=$build/root
# Then the packages, by apt in the tree: debootstrap's own --include orders
# the configuration of a long list badly (trixie's lintian stack fails it).
# systemd-nspawn gives apt's scripts /proc, /dev and the host's network.
echo "deb $mirror $suite main" > "$root/etc/apt/sources.list"
if ! timeout 1500 systemd-nspawn --quiet --register=no --keep-unit -D "$root" --pipe \
       /bin/sh -c "export DEBIAN_FRONTEND=noninteractive; apt-get -qq update && \
                   apt-get -qq install -y --no-install-recommends $packages" >"$build/apt.log" 2>&1; then
  tail -n 30 "$build/apt.log" >&2
  die "installing the packages in the tree failed (apt's last lines above)"
fi

# The downloaded archives are not needed any more; a fresh machine id on every
# boot (nspawn gives the container one when the file is empty).
rm -f "$root"/var/cache/apt/archives/*.deb "$root"/var/cache/apt/*.bin
rm -rf "$root"/var/lib/apt/lists/*
# The tree installs local .debs only: no apt sources (nor the mirror's name) in it.
echo "# no sources: the imufuse test tree installs local .debs only" > "$root/etc/apt/sources.list"
rm -f "$root"/etc/apt/sources.list.d/*
: > "$root/etc/machine-id"
rm -f "$root/var/lib/dbus/machine-id"
printf '%s\n' "$suite" > "$root/etc/hostname"
# (The key stands for the mirror: its name is written nowhere.)
printf 'suite=%s\nvariant=%s\npackages=%s\nformat=%s\nkey=%s\nbuilt=%s\n' \
  "$suite" "$variant" "$packages" "$format" "$key" "$(date -u +%FT%TZ)" > "$root/.imufuse-tree"

mv "$root" "$tree" || die "mv $root $tree"
touch "$tree.used"
say "built in $(( $(date +%s) - start )) s, $(du -sh "$tree" | cut -f1)"
echo "$tree"
