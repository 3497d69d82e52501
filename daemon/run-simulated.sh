#!/bin/bash
# The main job on a machine with no sensors: imufused on the simulated array
# (the paper's four sensors, Table 1 noise, 200 Hz) and the live view of its
# fused output (imufuse top). Ctrl-C or q ends both; the daemon's log is
# printed when the view ends, or at once when the daemon does not start.
#   BUILD=DIR  the build tree to run from (default build/main)
set -uo pipefail
cd "$(dirname "$0")/.."
build=${BUILD:-build/main}
for b in imufused imufuse; do
  if [ ! -x "$build/daemon/$b" ]; then
    echo "run-simulated: $build/daemon/$b not found: build it first (cmake --build $build)," \
         "or point BUILD= at your build tree" >&2
    exit 1
  fi
done
dir=$(mktemp -d "${TMPDIR:-/tmp}/imufuse-demo.XXXXXX") || exit 1
daemon=
show_log() { [ -s "$dir/imufused.log" ] && { echo "--- imufused's log ($1):" >&2; cat "$dir/imufused.log" >&2; }; }
cleanup() {
  if [ -n "$daemon" ] && kill -0 "$daemon" 2>/dev/null; then
    kill -TERM "$daemon" 2>/dev/null
    wait "$daemon" 2>/dev/null
    show_log "stopped"
  fi
  rm -rf "$dir"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# As root the daemon would become the user imufuse (which cannot write to
# $dir) or refuse without one: a demo keeps root.
as_root=()
[ "$(id -u)" -eq 0 ] && as_root=(--allow-root)
"$build/daemon/imufused" --simulate --socket "$dir/imufused.sock" --mirror "$dir/iio" "${as_root[@]}" \
  2>"$dir/imufused.log" &
daemon=$!
for _ in $(seq 100); do
  [ -S "$dir/imufused.sock" ] && break
  if ! kill -0 "$daemon" 2>/dev/null; then
    wait "$daemon"
    echo "run-simulated: imufused exited at start (status $?)" >&2
    show_log "start"
    daemon=
    exit 1
  fi
  sleep 0.05
done
if [ ! -S "$dir/imufused.sock" ]; then
  echo "run-simulated: imufused made no socket in 5 s" >&2
  exit 1
fi
echo "imufused running (pid $daemon); socket $dir/imufused.sock, IIO mirror $dir/iio" >&2
"$build/daemon/imufuse" top --socket "$dir/imufused.sock"
