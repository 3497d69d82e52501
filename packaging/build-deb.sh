#!/bin/bash
# Builds the Debian packages of imufuse (imufused, imufuse-tools,
# libimufuse-dev and their -dbgsym) into OUTDIR:
#
#     packaging/build-deb.sh OUTDIR
#
# A copy of the source tree (the files git knows or would add, so no build
# trees) gets packaging/debian/ as debian/, and `dpkg-buildpackage -us -uc -b`
# runs in it. OUTDIR receives the .deb, .changes and .buildinfo files and
# build.log. JOBS sets the parallelism (default: nproc). Needs the packages of
# packaging/install-deps.sh.
set -euo pipefail

if [ $# -ne 1 ]; then
  echo "usage: $0 OUTDIR" >&2
  exit 64
fi
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$1"
out=$(cd "$1" && pwd)
jobs=${JOBS:-$(nproc)}

version=$(dpkg-parsechangelog -l "$root/packaging/debian/changelog" -S Version)
project_version=$(sed -n 's/^project(imufuse VERSION \([0-9.]*\).*/\1/p' "$root/CMakeLists.txt")
if [ "${version%%-*}" != "$project_version" ]; then
  echo "build-deb: packaging/debian/changelog is at $version, CMakeLists.txt at $project_version:" \
       "add a changelog entry (dch -v $project_version)" >&2
  exit 65
fi

# IMUFUSE_DEB_WORK: a fixed, empty work directory instead of a fresh one, so
# that the compiler sees the same paths every run (the Debian 13 run's
# ccache, tests/debian/trixie_test.sh, in a container whose /tmp is its own).
if [ -n "${IMUFUSE_DEB_WORK:-}" ]; then
  work=$IMUFUSE_DEB_WORK
  rm -rf "$work" && mkdir -p "$work"
else
  work=$(mktemp -d "${TMPDIR:-/tmp}/imufuse-deb.XXXXXX")
fi
trap 'rm -rf "$work"' EXIT
src=$work/imufuse-$version
mkdir "$src"

# The tree: tracked and untracked-but-not-ignored files as they are now.
if git -C "$root" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  git -C "$root" ls-files -z --cached --others --exclude-standard |
    tar -C "$root" --null -T - --ignore-failed-read -cf - 2>/dev/null | tar -C "$src" -xf -
else
  tar -C "$root" --exclude='./build*' --exclude='./obj-*' --exclude=./.git -cf - . | tar -C "$src" -xf -
fi
rm -rf "$src/debian"
cp -a "$root/packaging/debian" "$src/debian"

rm -f "$out"/*.deb "$out"/*.changes "$out"/*.buildinfo
echo "build-deb: dpkg-buildpackage -us -uc -b in $src (log: $out/build.log)" >&2
start=$(date +%s)
if ! (cd "$src" && dpkg-buildpackage -us -uc -b -j"$jobs") >"$out/build.log" 2>&1; then
  tail -n 40 "$out/build.log" >&2
  echo "build-deb: dpkg-buildpackage failed; the whole log is $out/build.log" >&2
  exit 1
fi

mv "$work"/*.deb "$work"/*.changes "$work"/*.buildinfo "$out"/
echo "build-deb: built in $(( $(date +%s) - start )) s:" >&2
(cd "$out" && ls -1 ./*.deb ./*.changes) >&2
