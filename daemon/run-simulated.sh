#!/bin/bash
# The main job on a machine with no sensors: imufused on the simulated array
# (the paper's four sensors, Table 1 noise, 200 Hz) and the live view of its
# fused output. Ctrl-C or q ends both. BUILD picks the build tree.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD:-build/main}
dir=$(mktemp -d /tmp/imufuse-demo.XXXXXX)
# As root the daemon would become the user imufuse (which cannot write to
# $dir) or refuse without one: a demo keeps root.
as_root=()
[ "$(id -u)" -eq 0 ] && as_root=(--allow-root)
"$build/daemon/imufused" --simulate --socket "$dir/imufused.sock" --mirror "$dir/iio" "${as_root[@]}" \
  2>"$dir/imufused.log" &
daemon=$!
trap 'kill "$daemon" 2>/dev/null; wait "$daemon" 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do [ -S "$dir/imufused.sock" ] && break; sleep 0.05; done
echo "imufused running (pid $daemon); socket $dir/imufused.sock, IIO mirror $dir/iio" >&2
"$build/daemon/imufuse" top --socket "$dir/imufused.sock"
