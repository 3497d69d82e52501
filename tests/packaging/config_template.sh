#!/bin/bash
# etc/imufused.conf, the configuration the package installs, against the real
# parser and daemon:
#  - the file, its worked examples (i2cdev, sim) and its commented-out keys all
#    pass `imufused --check-config`;
#  - every key the parser knows is described in the file and in imufused.conf(5);
#  - on a machine without the configured GPIO chip the daemon exits 78 with one
#    line naming the config key (what a fresh install does without sensors);
#  - the sim example runs: the daemon comes up on it and answers `imufuse status`.
#   config_template.sh SOURCE_DIR IMUFUSED IMUFUSE
set -uo pipefail
src=$1 imufused=$2 imufuse=$3
conf=$src/etc/imufused.conf
tmp=$(mktemp -d "${TMPDIR:-/tmp}/imufuse-conf.XXXXXX")
daemon_pid=
cleanup() {
  [ -n "$daemon_pid" ] && kill "$daemon_pid" 2>/dev/null && wait "$daemon_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
# Run as root (CI), the daemon would become the user `imufuse` or refuse
# without one (issue 12); these runs are of the configuration, as root.
as_root=()
[ "$(id -u)" -eq 0 ] && as_root=(--allow-root)

check() {  # check NAME FILE: --check-config must accept FILE
  local out
  if out=$("$imufused" --check-config --config "$2" 2>&1); then
    echo "ok  $1: $out"
  else
    bad "$1 does not pass --check-config: $out"
  fi
}

# The worked example NAME: its indented lines (after "#   ") replace the file's
# [acquisition] and [acquisition.*] tables.
example() {
  awk -v name="$1" '
    /^# Worked example:/ { inex = index($0, "\"" name "\"") > 0; next }
    /^# -----/ { inex = 0; next }
    inex && /^#   / { ex = ex substr($0, 5) "\n"; next }
    /^\[/ { skip = ($0 ~ /^\[acquisition(\.[a-z0-9-]+)?\]$/) }
    !skip { body = body $0 "\n" }
    END { if (ex == "") exit 1; printf "%s\n%s", ex, body }
  ' "$conf"
}

check "etc/imufused.conf" "$conf"
for name in i2cdev sim; do
  if example "$name" > "$tmp/$name.conf"; then
    check "the worked example \"$name\"" "$tmp/$name.conf"
  else
    bad "etc/imufused.conf has no worked example \"$name\""
  fi
done
# Every commented-out "# key = value" line before the examples, uncommented
# (the process-noise alternatives in place of the bandwidths).
awk '/^# Worked example:/ { stop = 1 }
     !stop && /^# [a-z_]+ = / && !/_process_noise = / { sub(/^# /, "") } { print }' \
  "$conf" > "$tmp/optional.conf"
# socket.group must name a group of this machine (check_on_host); the package
# creates the one the file names, a build machine may not have it.
group=$(sed -n 's/^group = "\(.*\)"$/\1/p' "$tmp/optional.conf")
if [ -n "$group" ] && ! getent group "$group" >/dev/null; then
  sed -i "s/^group = \"$group\"\$/group = \"$(id -gn)\"/" "$tmp/optional.conf"
  echo "ok  (no group '$group' here: the commented-out socket.group is checked as '$(id -gn)')"
fi
check "the commented-out keys" "$tmp/optional.conf"
awk '/^# Worked example:/ { stop = 1 }
     !stop && /^# [a-z]+_process_noise = / { sub(/^# /, "") }
     !stop && /^[a-z]+_bandwidth = / { next } { print }' "$conf" > "$tmp/process-noise.conf"
check "the process-noise tuning" "$tmp/process-noise.conf"

# Every key of the parser, in the template and in the man page.
keys=$(grep -oE '\b[a-z]+\.(number|string|boolean|choice|vec3|mat3|lines|strings|table|node)\("[a-z0-9_-]+"' \
         "$src/daemon/config/daemon_config.cpp" | sed -E 's/.*\("([^"]+)"/\1/' | sort -u)
for t in $(grep -oE 'tuning\(s, "[a-z]+"' "$src/daemon/config/daemon_config.cpp" | grep -oE '"[a-z]+"' | tr -d '"'); do
  keys="$keys ${t}_bandwidth ${t}_process_noise"
done
n=0
for k in $keys; do
  n=$((n + 1))
  grep -qE "(^|[^a-z_])${k}([^a-z_]|$)" "$conf" || bad "key $k is not in etc/imufused.conf"
  grep -qE "(^|[^a-z_])${k}([^a-z_]|$)" "$src/docs/man/imufused.conf.5" || bad "key $k is not in docs/man/imufused.conf.5"
done
echo "ok  all $n keys of the parser are in etc/imufused.conf and imufused.conf(5)"

# No GPIO chip: one line naming the key, exit 78.
no_chip() {  # no_chip NAME FILE
  local out status=0
  out=$(timeout 20 "$imufused" --config "$2" --socket "$tmp/s" --mirror "$tmp/iio" "${as_root[@]}" 2>&1 >/dev/null) || status=$?
  if [ "$status" -ne 78 ]; then
    bad "$1: exit $status, not 78: $out"
  elif [ "$(printf '%s\n' "$out" | wc -l)" -ne 1 ]; then
    bad "$1: more than one line on stderr: $out"
  elif ! grep -qE '^<3>imufused: acquisition\.gpio\.[a-z_]+: ' <<<"$out"; then
    bad "$1: the line does not name an acquisition.gpio key: $out"
  else
    echo "ok  $1: exit 78, one line: $out"
  fi
}
sed 's/^chip = .*/chip = "imufuse-test-no-such-chip"/' "$conf" > "$tmp/nochip.conf"
no_chip "a missing GPIO chip" "$tmp/nochip.conf"
if ! ls /dev/gpiochip* >/dev/null 2>&1; then
  no_chip "etc/imufused.conf on this machine (no GPIO chip at all)" "$conf"
fi

# The sim example runs.
if [ -f "$tmp/sim.conf" ]; then
  "$imufused" --config "$tmp/sim.conf" --socket "$tmp/sim.sock" --mirror "$tmp/iio" "${as_root[@]}" 2>"$tmp/sim.log" &
  daemon_pid=$!
  for _ in $(seq 100); do [ -S "$tmp/sim.sock" ] && break; sleep 0.1; done
  if out=$(timeout 10 "$imufuse" status --socket "$tmp/sim.sock" 2>&1) && grep -q 'backend *sim' <<<"$out"; then
    echo "ok  the sim example runs: $(grep -E '^ *(backend|sensors)' <<<"$out" | tr -s ' ' | tr '\n' ';')"
  else
    bad "the sim example does not run: $out $(cat "$tmp/sim.log")"
  fi
fi
exit $fail
