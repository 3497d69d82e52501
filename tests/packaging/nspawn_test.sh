#!/bin/bash
# The installed packages under a real systemd, in a booted container:
#
#     nspawn_test.sh DEB_DIR SOURCE_DIR
#
# `systemd-nspawn --keep-unit --register=no --boot` on an overlay of the
# cached minbase tree (nspawn_root.sh) of IMUFUSE_NSPAWN_SUITE (bookworm by
# default; trixie_test.sh runs it on trixie), driven from outside with
# `nsenter -t INIT -a` (INIT: the container's systemd, the child of
# systemd-nspawn). In it, as root unless said:
#   install   dpkg -i imufused and imufuse-tools: the user and groups, the socket
#             enabled and listening, the service enabled and not started
#   1 socket activation: a connection (`imufuse status`) starts the service; it
#             is active (READY=1, Type=notify, or notify-reload where the
#             package was built for systemd >= 253) with a STATUS=; the sandbox
#             (user imufuse, groups gpio and i2c, no capabilities, no new
#             privileges, the unit's seccomp filter on top of nspawn's)
#   2 clients: `imufuse status` as a user outside imufuse-admin; `imufuse set`
#             refused for that user (exit 77), accepted for a member and root
#   3 reload: `systemctl reload` succeeds on minbase (no /bin/kill there; with
#             Type=notify-reload systemd signals the daemon itself), same
#             MainPID, the daemon logged it and applied the edited bandwidth
#   4 watchdog: the daemon SIGSTOPped is killed (SIGABRT, result watchdog)
#             within WatchdogSec + margin and restarted
#   5 crash: SIGSEGV, restarted (Restart=on-failure)
#   6 stop: `systemctl stop` both units: inactive, no process, no socket file
#   7 unconfigured: the shipped configuration (gpiochip0, absent here) under
#             --standby-on-error: active with STATUS "not configured: ...", a
#             VERSION greeting then an ERROR naming acquisition.gpio.chip and
#             "systemctl reload imufused" for every command, the watchdog kept,
#             no restart, nothing failed; then a valid config and a reload bring
#             it up with the same MainPID
#   8 exit 78 without --standby-on-error (a drop-in): failed, not restarted
#             (RestartPreventExitStatus=78)
#   9 realtime: LimitRTPRIO= and LimitMEMLOCK= in /proc/MAINPID/limits when this
#             host lets anyone raise a hard limit (CAP_SYS_RESOURCE), else a note
#             saying what stops them; and with CAP_SYS_NICE and CAP_IPC_LOCK given
#             by a drop-in, both threads SCHED_FIFO and the memory locked
#   purge     dpkg --purge under systemd stops both running units and removes
#             them and /run/imufuse; the container powers off
# Every wait is bounded. The container and every mount and cgroup of the run
# go on any exit: the EXIT trap, and, when the script itself is killed
# (SIGKILL from a ctest timeout), a detached guard process that waits for it;
# a later run removes what both missed (a reboot).
#
# Skips (77) when not root or when a tool is missing, except under CI=true,
# where that fails. The tree cache: ${IMUFUSE_TEST_CACHE:-/var/cache/imufuse-tests}.
set -uo pipefail

self=$(readlink -f "$0")
prefix=${TMPDIR:-/tmp}/imufuse-nspawn.

# --- state of a run, and its cleanup (also the guard's and a later run's) -------------------
starttime() { local s; s=$(cat "/proc/$1/stat" 2>/dev/null) || return 1; s=${s##*) }; set -- $s; echo "${20}"; }
alive() { [ -n "$1" ] && [ "$(starttime "$1" 2>/dev/null)" = "$2" ]; }

cleanup_run() {  # cleanup_run WORK: undo everything the run in WORK set up
  local d=$1 np ns cg pids
  [ -d "$d" ] || return 0
  np=$(cat "$d/nspawn.pid" 2>/dev/null) ns=$(cat "$d/nspawn.start" 2>/dev/null)
  if alive "$np" "$ns"; then  # politely first: nspawn turns SIGTERM into a poweroff
    kill -TERM "$np" 2>/dev/null
    for _ in $(seq 60); do alive "$np" "$ns" || break; sleep 0.25; done
  fi
  # Whatever is left in the run's cgroups (the container's processes, nspawn).
  for _ in $(seq 40); do
    pids=""
    while read -r cg; do
      [ -d "$cg" ] || continue
      [ -e "$cg/cgroup.kill" ] && echo 1 > "$cg/cgroup.kill" 2>/dev/null
      pids="$pids $(find "$cg" -name cgroup.procs -exec cat {} + 2>/dev/null | tr '\n' ' ')"
    done < <(cat "$d/cgroups" 2>/dev/null)
    [ -z "${pids// /}" ] && break
    # shellcheck disable=SC2086
    kill -KILL $pids 2>/dev/null
    sleep 0.25
  done
  if mountpoint -q "$d/root" 2>/dev/null; then
    for _ in $(seq 20); do umount "$d/root" 2>/dev/null && break; sleep 0.25; done
    mountpoint -q "$d/root" && umount -l "$d/root"
  fi
  while read -r cg; do
    [ -d "$cg" ] && find "$cg" -depth -type d -exec rmdir {} + 2>/dev/null
    [ -d "$cg" ] && echo "cleanup: could not remove the cgroup $cg"
  done < <(cat "$d/cgroups" 2>/dev/null)
  local machine; machine=$(cat "$d/machine" 2>/dev/null)
  [ -n "$machine" ] && rm -rf "/run/systemd/nspawn/propagate/$machine"
  if mountpoint -q "$d/root" 2>/dev/null; then
    echo "cleanup: $d/root is still mounted; leaving $d"
  else
    rm -rf "$d"
  fi
}

if [ "${1:-}" = --guard ]; then  # --guard PID STARTTIME WORK: clean up after PID if it dies first
  while alive "$2" "$3" && [ -d "$4" ]; do sleep 1; done
  [ -d "$4" ] && cleanup_run "$4"
  exit 0
fi

[ $# -eq 2 ] || { echo "usage: $0 DEB_DIR SOURCE_DIR" >&2; exit 64; }
debs=$1 src=$2
skip() {
  if [ "${CI:-}" = true ]; then echo "FAIL: $* (under CI=true this is a failure, not a skip)"; exit 1; fi
  echo "SKIP: $*"; exit 77
}
[ "$(id -u)" -eq 0 ] || skip "the container test needs root (systemd-nspawn, mounts, cgroups)"
for tool in systemd-nspawn:systemd-container nsenter:util-linux debootstrap:debootstrap \
            dpkg-deb:dpkg cc:gcc flock:util-linux mountpoint:util-linux; do
  command -v "${tool%%:*}" >/dev/null 2>&1 ||
    skip "no ${tool%%:*} (package ${tool#*:}; packaging/install-deps.sh installs it)"
done
grep -qw overlay /proc/filesystems || modprobe overlay 2>/dev/null
grep -qw overlay /proc/filesystems || skip "no overlay file system in this kernel"
for p in imufused imufuse-tools; do
  ls "$debs/${p}_"*.deb >/dev/null 2>&1 || { echo "FAIL: no $p .deb in $debs (did packaging.debs.build run?)"; exit 1; }
done

# Runs killed with their guard (a reboot, say) left these.
for d in "$prefix"*; do
  [ -f "$d/owner" ] || continue
  read -r opid ostart gpid gstart < "$d/owner"
  alive "$opid" "$ostart" || alive "${gpid:-}" "${gstart:-}" ||
    { echo "cleanup: a killed run left $d; removing it"; cleanup_run "$d"; }
done

fail=0
bad() { echo "FAIL: $*"; fail=$((fail + 1)); }
ok() { echo "ok  $*"; }
note() { echo "note: $*"; }
okif() { [ "$fail" -eq "$1" ] && ok "$2"; }
t0=$(date +%s)

# --- the tree ----------------------------------------------------------------------------------
status=0
tree=$(bash "$src/tests/packaging/nspawn_root.sh" "$debs") || status=$?
case $status in
  0) ;;
  77) skip "nspawn_root.sh could not build the tree (above)" ;;
  *) echo "FAIL: nspawn_root.sh failed (exit $status)"; exit 1 ;;
esac
ok "tree $tree ($(( $(date +%s) - t0 )) s)"

# --- the run's overlay, cgroups and guard -------------------------------------------------------
work=$(mktemp -d "${prefix}XXXXXX") || { echo "FAIL: mktemp"; exit 1; }
machine=imufuse-test-$$
echo "$machine" > "$work/machine"
# (Only the script's own shell: a subshell that fails must not take the run down.)
trap '[ "$BASHPID" = "$$" ] && cleanup_run "$work"' EXIT
trap 'exit 1' INT TERM HUP
( setsid bash "$self" --guard "$$" "$(starttime $$)" "$work" </dev/null >/dev/null 2>&1 & echo $! > "$work/guard.pid" )
gpid=$(cat "$work/guard.pid")
echo "$$ $(starttime $$) $gpid $(starttime "$gpid")" > "$work/owner"

mkdir "$work/upper" "$work/ovl" "$work/root"
if ! mount -t overlay overlay -o "lowerdir=$tree,upperdir=$work/upper,workdir=$work/ovl" "$work/root"; then
  echo "FAIL: cannot mount an overlay on $tree"; exit 1
fi
root=$work/root

# The container's systemd manages cgroups below the ones nspawn runs in:
# give it ones of its own, under ours, in every hierarchy systemd uses.
cgroups_of_self() {
  local fs=/sys/fs/cgroup
  if [ "$(stat -f -c %T "$fs")" = cgroup2fs ]; then
    echo "$fs$(sed -n 's/^0:://p' /proc/self/cgroup)"
  else
    [ "$(stat -f -c %T "$fs/unified" 2>/dev/null)" = cgroup2fs ] && echo "$fs/unified$(sed -n 's/^0:://p' /proc/self/cgroup)"
    [ -d "$fs/systemd" ] && echo "$fs/systemd$(sed -n 's/^[0-9]*:name=systemd://p' /proc/self/cgroup)"
  fi
}
cgroups_of_self | sed "s|/*\$|/$machine|" > "$work/cgroups"
[ -s "$work/cgroups" ] || skip "no cgroup2 nor name=systemd hierarchy under /sys/fs/cgroup"
while read -r cg; do mkdir "$cg" || { echo "FAIL: mkdir $cg"; exit 1; }; done < "$work/cgroups"

# What goes in: our two packages and the raw protocol client.
mkdir -p "$root/var/tmp/imufuse-debs" "$root/usr/local/bin"
cp "$(ls "$debs"/imufused_*.deb | head -n 1)" "$(ls "$debs"/imufuse-tools_*.deb | head -n 1)" "$root/var/tmp/imufuse-debs/"
if ! out=$(cc -std=c11 -O2 -Wall -Wextra -Werror -static -o "$root/usr/local/bin/nspawn_client" \
             "$src/tests/packaging/nspawn_client.c" 2>&1); then
  echo "FAIL: building nspawn_client.c: $out"; exit 1
fi

# --- boot --------------------------------------------------------------------------------------
# CAP_IPC_LOCK: without it nspawn's own seccomp filter refuses mlock*() to
# everything in the container (EPERM), whatever the limits. The rlimits: the
# unit's LimitRTPRIO=90 and LimitMEMLOCK=infinity need PID 1 allowed to set
# them (CAP_SYS_RESOURCE); these raise PID 1's own where the host permits.
host_caps=$(awk '/^CapBnd/ { print $2 }' /proc/self/status)
can_raise_limits=0
(( 0x$host_caps >> 24 & 1 )) && can_raise_limits=1   # CAP_SYS_RESOURCE is bit 24
(
  while read -r cg; do echo "$BASHPID" > "$cg/cgroup.procs" || exit 1; done < "$work/cgroups"
  exec systemd-nspawn --quiet --keep-unit --register=no --machine="$machine" -D "$root" \
    --boot --console=passive --private-network --link-journal=no --resolv-conf=off --timezone=off \
    --capability=CAP_IPC_LOCK --rlimit=RTPRIO=95 --rlimit=MEMLOCK=infinity
) > "$work/nspawn.log" 2>&1 < /dev/null &
nspawn_pid=$!
echo "$nspawn_pid" > "$work/nspawn.pid"
starttime "$nspawn_pid" > "$work/nspawn.start"

init=
for _ in $(seq 120); do
  init=$(pgrep -P "$nspawn_pid" 2>/dev/null | head -n 1)
  [ -n "$init" ] && [ "$(cat "/proc/$init/comm" 2>/dev/null)" = systemd ] && break
  init=
  kill -0 "$nspawn_pid" 2>/dev/null || break
  sleep 0.25
done
if [ -z "$init" ]; then
  echo "FAIL: systemd-nspawn did not start the container's systemd:"; tail -n 30 "$work/nspawn.log"; exit 1
fi

# ct CMD...: CMD in the container, with a clean environment, at most 60 s.
ct() {
  nsenter -t "$init" -a -- timeout "${ct_timeout:-60}" \
    env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 \
    SYSTEMD_PAGER=cat SYSTEMD_COLORS=0 "$@"
}
show() { ct systemctl show -P "$2" "$1"; }
# as USER CMD...: CMD as USER with its groups
as() { local u=$1; shift; ct setpriv --reuid="$u" --regid="$u" --init-groups -- "$@"; }
# wait_for SECONDS CMD...: poll CMD every 0.25 s until it succeeds; 1 on timeout
wait_for() {
  local end=$(( $(date +%s%N) + $1 * 1000000000 )); shift
  until "$@"; do [ "$(date +%s%N)" -lt "$end" ] || return 1; sleep 0.25; done
}
# section TITLE: a heading, and the end of the test when the container died
section() {
  echo "--- $*"
  [ -d "/proc/$init" ] && [ "$(cat "/proc/$init/comm" 2>/dev/null)" = systemd ] && return 0
  bad "the container is gone (its systemd, host pid $init, exited): $(tail -n 5 "$work/nspawn.log" | tr '\n' ';')"
  echo "nspawn test: $fail checks failed"
  exit 1
}
cursor() { ct journalctl -q -n 1 -o export | sed -n 's/^__CURSOR=//p'; }
# journal_since CURSOR [journalctl options]: the unit's messages after CURSOR
journal_since() { local c=$1; shift; ct journalctl -q -u imufused.service --no-pager -o cat ${c:+--after-cursor="$c"} "$@"; }
# daemon_since CURSOR: the daemon's own messages (stderr) after CURSOR
# (Filtered from -u's output: journalctl 252 with field matches and
# --after-cursor shows nothing when the cursor's entry does not match.)
daemon_since() {
  ct journalctl -q -u imufused.service --no-pager -o short ${1:+--after-cursor="$1"} |
    sed -n 's/^.* imufused\[[0-9]*\]: //p'
}
# log_has CURSOR REGEX: wait up to 5 s for a line of the unit's journal
log_has() { local _c=$1 _re=$2; wait_for 5 _log_grep; }
_log_grep() { journal_since "$_c" | grep -Eq "$_re"; }

# (is-system-running --wait needs D-Bus, which this tree does not have.)
booted() { state=$(ct systemctl is-system-running 2>&1); case $state in running|degraded|maintenance|stopping) return 0;; esac; return 1; }
boot_start=$(date +%s%N)
wait_for 90 booted
boot_ms=$(( ($(date +%s%N) - boot_start) / 1000000 ))
if [ "$state" = running ]; then
  ok "booted: systemd $(ct systemctl --version | awk 'NR == 1 { print $2 }') is the container's PID 1 (host pid $init), state running after $boot_ms ms"
else
  bad "the container's state is '$state' after $boot_ms ms: $(ct systemctl --failed --plain --no-legend 2>&1 | tr '\n' ';')"
  [ "$state" = degraded ] || { tail -n 30 "$work/nspawn.log"; exit 1; }
fi

# --- install -------------------------------------------------------------------------------------
if out=$(ct sh -c 'dpkg -i /var/tmp/imufuse-debs/*.deb' 2>&1); then
  ok "dpkg -i $(ls "$root/var/tmp/imufuse-debs" | tr '\n' ' ')under systemd"
else
  printf '%s\n' "$out"; echo "FAIL: dpkg -i in the container"; exit 1
fi
# A headless board: imufused and imufuse-tools (and their dependencies, in the tree) bring
# no X11 library, and --plot F.png still works (FreeType and libpng, no cairo).
x11=$(ct dpkg-query -W -f='${Package} ${db:Status-Status}\n' 2>/dev/null | awk '$2 == "installed" && $1 ~ /^lib(x11|xcb|cairo|xext|xrender)/ { print $1 }' | tr '\n' ' ')
if [ -z "$x11" ]; then ok "no X11 library installed (libx11, libxcb, libcairo, libxext, libxrender)"; else bad "X11 libraries installed: $x11"; fi
if out=$(ct sh -c 'cd /var/tmp && imufuse simulate -o s.csv --sensors 1 --seconds 20 >/dev/null 2>&1 && imufuse allan -i s.csv -o a.csv --plot a.png >/dev/null 2>&1 && head -c 8 a.png | od -An -c' 2>&1) && grep -q 'P   N   G' <<<"$out"; then
  ok "imufuse allan --plot F.png works in the headless tree"
else
  bad "imufuse allan --plot F.png in the container: $out"
fi
n=$fail
[ "$(show imufused.socket UnitFileState)/$(show imufused.socket SubState)" = enabled/listening ] ||
  bad "imufused.socket after installation: $(show imufused.socket UnitFileState)/$(show imufused.socket SubState) (expected enabled/listening)"
[ "$(show imufused.service UnitFileState)/$(show imufused.service ActiveState)" = enabled/inactive ] ||
  bad "imufused.service after installation: $(show imufused.service UnitFileState)/$(show imufused.service ActiveState) (expected enabled/inactive)"
for g in imufuse imufuse-admin gpio i2c; do ct getent group "$g" >/dev/null || bad "no group $g in the container"; done
ct getent passwd imufuse >/dev/null || bad "no user imufuse in the container"
okif "$n" "postinst: user imufuse, groups imufuse imufuse-admin gpio i2c; imufused.socket enabled and listening, imufused.service enabled, not started"
ct cp /etc/imufuse/imufused.conf /root/imufused.conf.shipped
ct useradd --no-create-home --shell /usr/sbin/nologin tester
ct useradd --no-create-home --shell /usr/sbin/nologin --groups imufuse-admin admin1

# The simulated array. (gyro_bandwidth changes in the reload check.)
sim_config() {
  printf '# nspawn_test.sh: the simulated array\n[acquisition]\nbackend = "sim"\nrate = 200\n\n'
  printf '[fusion]\ngyro_bandwidth = %s\naccel_bandwidth = 10.0\n\n[socket]\nadmin_group = "imufuse-admin"\n' "$1"
}
write_sim_config() { sim_config "$1" | ct sh -c 'cat > /etc/imufuse/imufused.conf'; }
write_sim_config 10.0
if out=$(ct imufused --check-config --config /etc/imufuse/imufused.conf 2>&1) && grep -q 'ok (sim backend' <<<"$out"; then
  ok "sim config written: $(head -n 1 <<<"$out")"
else
  bad "imufused --check-config on the sim config: $out"
fi

# --- 1. socket activation --------------------------------------------------------------------------
section "1. socket activation"
c=$(cursor)
if [ "$(show imufused.service ActiveState)" = inactive ] && [ "$(show imufused.socket SubState)" = listening ]; then
  if out=$(ct imufuse status 2>&1) && grep -q '^ *backend *sim' <<<"$out"; then
    ok "the first connection (imufuse status) started imufused.service through the socket and was answered"
  else
    bad "imufuse status through the socket: $out"
  fi
else
  bad "before the first connection: service $(show imufused.service ActiveState), socket $(show imufused.socket SubState)"
fi
wait_for 10 eval '[ -n "$(show imufused.service StatusText)" ]'
active=$(show imufused.service ActiveState)/$(show imufused.service SubState)
status_text=$(show imufused.service StatusText)
if [ "$active" = active/running ] && [ -n "$status_text" ] && log_has "$c" '^Started imufused.service'; then
  ok "imufused.service $active (Type=$(show imufused.service Type): READY=1 came), STATUS=\"$status_text\""
else
  bad "imufused.service $active, STATUS=\"$status_text\"; journal: $(journal_since "$c" | tail -n 5 | tr '\n' ';')"
fi
main=$(show imufused.service MainPID)
proc=$(ct cat "/proc/$main/status")
pid1_filters=$(ct awk '/^Seccomp_filters/ { print $2 }' /proc/1/status)
uid=$(ct id -u imufuse)
gids=$(for g in gpio i2c; do ct getent group "$g" | cut -d: -f3; done)
n=$fail
grep -q "^Uid:[[:space:]]*${uid}[[:space:]]" <<<"$proc" || bad "the daemon's uid is not imufuse ($uid): $(grep ^Uid <<<"$proc")"
for g in $gids; do grep -Eq "^Groups:.*[[:space:]]$g( |\$)" <<<"$proc" || bad "the daemon is not in group $g: $(grep ^Groups <<<"$proc")"; done
grep -q '^CapEff:[[:space:]]*0*$' <<<"$proc" || bad "the daemon has capabilities: $(grep ^CapEff <<<"$proc")"
grep -q '^CapBnd:[[:space:]]*0*$' <<<"$proc" || bad "the daemon's bounding set is not empty: $(grep ^CapBnd <<<"$proc")"
grep -q '^NoNewPrivs:[[:space:]]*1' <<<"$proc" || bad "NoNewPrivs is not set"
filters=$(awk '/^Seccomp_filters/ { print $2 }' <<<"$proc")
{ grep -q '^Seccomp:[[:space:]]*2' <<<"$proc" && [ "${filters:-0}" -gt "${pid1_filters:-0}" ]; } ||
  bad "no seccomp filter of the unit's own: $(grep ^Seccomp <<<"$proc" | tr '\n' ' ') (the container's PID 1 has $pid1_filters)"
okif "$n" "sandbox: uid imufuse, groups $(grep ^Groups <<<"$proc" | cut -f2 | xargs) (gpio, i2c: $(echo $gids)), no capabilities, no new privileges, $filters seccomp filters ($pid1_filters of them nspawn's)"
limits=$(ct grep -E '^Max (realtime priority|locked memory)' "/proc/$main/limits" | tr -s ' ')
start_line=$(journal_since "$c" | grep -m1 'SCHED_FIFO [0-9]*;')

# --- 2. clients, and who may `set` ---------------------------------------------------------------
section "2. clients; set and the admin group"
if out=$(as tester imufuse status 2>&1) && grep -q '^ *backend *sim' <<<"$out"; then
  ok "imufuse status as tester (groups: $(ct id -nG tester)): $(grep -E '^ *rate' <<<"$out" | tr -s ' ')"
else
  bad "imufuse status as tester: $out"
fi
st=0; out=$(as tester imufuse set gyro-bandwidth 5 2>&1) || st=$?
if [ "$st" -eq 77 ] && grep -q 'permission denied' <<<"$out"; then
  ok "imufuse set as tester refused, exit 77: $out"
else
  bad "imufuse set as tester (not in imufuse-admin): exit $st: $out"
fi
st=0; out=$(as admin1 imufuse set gyro-bandwidth 6 2>&1) || st=$?
if [ "$st" -eq 0 ] && grep -q 'gyro bandwidth 6 Hz' <<<"$out"; then
  ok "imufuse set as admin1 (in imufuse-admin) accepted: $out"
else
  bad "imufuse set as admin1 (in imufuse-admin): exit $st: $out"
fi
st=0; out=$(ct imufuse set gyro-bandwidth 7 accel-bandwidth 7 2>&1) || st=$?
if [ "$st" -eq 0 ] && ct imufuse status 2>&1 | grep -q 'bandwidth *gyro 7 Hz, accel 7 Hz'; then
  ok "imufuse set as root accepted and in effect: $out"
else
  bad "imufuse set as root: exit $st: $out"
fi

# --- 3. reload ---------------------------------------------------------------------------------------
section "3. reload"
write_sim_config 8.0
c=$(cursor)
st=0; out=$(ct systemctl reload imufused.service 2>&1) || st=$?
if [ "$st" -eq 0 ] && [ "$(show imufused.service MainPID)" = "$main" ] &&
   [ "$(show imufused.service ActiveState)" = active ]; then
  ok "systemctl reload imufused: exit 0, MainPID $main unchanged, active"
else
  bad "systemctl reload imufused: exit $st: $out; MainPID $(show imufused.service MainPID) (was $main), $(show imufused.service ActiveState); ExecReload: $(show imufused.service ExecReload | sed 's/ ; ignore_errors.*//'); journal: $(journal_since "$c" | tail -n 4 | tr '\n' ';')"
fi
if wait_for 5 eval 'daemon_since "$c" | grep -qi reload'; then
  ok "the daemon logged it: $(daemon_since "$c" | grep -i -m1 reload)"
else
  bad "no reload message of the daemon in journalctl -u imufused: $(journal_since "$c" | tr '\n' ';')"
fi
if wait_for 5 eval 'ct imufuse status 2>&1 | grep -q "bandwidth *gyro 8 Hz"'; then
  ok "the edited gyro_bandwidth = 8 is in effect"
else
  bad "after the reload: $(ct imufuse status 2>&1 | grep bandwidth) (the file says gyro 8 Hz)"
fi

# restarted_after OLD_PID OLD_NRESTARTS: a new main process, active, one more restart
restarted_after() {
  local m; m=$(show imufused.service MainPID)
  [ "$m" != "$1" ] && [ "$m" != 0 ] && [ "$(show imufused.service ActiveState)" = active ] &&
    [ "$(show imufused.service NRestarts)" -gt "$2" ]
}

# --- 4. watchdog ---------------------------------------------------------------------------------------
section "4. watchdog"
main=$(show imufused.service MainPID) restarts=$(show imufused.service NRestarts)
wd=$(show imufused.service WatchdogUSec)
c=$(cursor)
t=$(date +%s%N)
ct sh -c "kill -STOP $main"
if wait_for 30 restarted_after "$main" "$restarts"; then
  secs=$(awk -v ns=$(( $(date +%s%N) - t )) 'BEGIN { printf "%.1f", ns / 1e9 }')
  if log_has "$c" 'Watchdog timeout' && log_has "$c" 'status=6/ABRT'; then
    ok "SIGSTOP: watchdog timeout (WatchdogSec=$wd), killed with SIGABRT, restarted: new MainPID $(show imufused.service MainPID), NRestarts $(show imufused.service NRestarts), active again $secs s after the stop"
  else
    bad "restarted, but not by the watchdog: $(journal_since "$c" | head -n 6 | tr '\n' ';')"
  fi
else
  bad "SIGSTOP: no restart within 30 s: MainPID $(show imufused.service MainPID), $(show imufused.service ActiveState), NRestarts $(show imufused.service NRestarts); $(journal_since "$c" | tail -n 5 | tr '\n' ';')"
  ct sh -c "kill -CONT $main" 2>/dev/null
fi

# --- 5. crash ---------------------------------------------------------------------------------------------
section "5. crash"
main=$(show imufused.service MainPID) restarts=$(show imufused.service NRestarts)
c=$(cursor)
t=$(date +%s%N)
ct sh -c "kill -SEGV $main"
if wait_for 30 restarted_after "$main" "$restarts" && log_has "$c" 'status=11/SEGV'; then
  secs=$(awk -v ns=$(( $(date +%s%N) - t )) 'BEGIN { printf "%.1f", ns / 1e9 }')
  ok "SIGSEGV: restarted (Restart=$(show imufused.service Restart), RestartSec=$(show imufused.service RestartUSec)): new MainPID $(show imufused.service MainPID), NRestarts $(show imufused.service NRestarts), active again after $secs s"
else
  bad "SIGSEGV: MainPID $(show imufused.service MainPID) (was $main), $(show imufused.service ActiveState), NRestarts $(show imufused.service NRestarts); $(journal_since "$c" | tail -n 5 | tr '\n' ';')"
fi

# --- 6. stop ---------------------------------------------------------------------------------------------
section "6. stop"
daemons() { ct sh -c 'for f in /proc/[0-9]*/comm; do read -r c < "$f" 2>/dev/null && case $c in imufused*) echo "${f#/proc/}";; esac; done' | sed 's|/comm||'; }
# The socket alone first: the service goes with it (Requires=imufused.socket).
ct systemctl stop imufused.socket
if [ "$(show imufused.service ActiveState)" = inactive ] && [ -z "$(daemons)" ]; then
  ok "systemctl stop imufused.socket stopped imufused.service too (Requires=imufused.socket)"
else
  bad "after stopping the socket alone: service $(show imufused.service ActiveState), processes: $(daemons | tr '\n' ' ')"
fi
ct systemctl start imufused.socket
ct imufuse status >/dev/null 2>&1
st=0; out=$(ct systemctl stop imufused.service imufused.socket 2>&1) || st=$?
if [ "$st" -eq 0 ] && [ "$(show imufused.service ActiveState)" = inactive ] && [ "$(show imufused.socket ActiveState)" = inactive ] &&
   [ -z "$(daemons)" ] && ! ct test -e /run/imufuse/imufused.sock; then
  ok "systemctl stop imufused.service imufused.socket: both inactive, no imufused process, no socket file"
else
  bad "stop: exit $st $out; service $(show imufused.service ActiveState), socket $(show imufused.socket ActiveState), processes: $(daemons | tr '\n' ' ')"
fi

# --- 7. unconfigured: the shipped configuration -----------------------------------------------------------
section "7. unconfigured (the shipped configuration, no gpiochip0 here)"
ct cp /root/imufused.conf.shipped /etc/imufuse/imufused.conf
if [ -z "$(ct dpkg --verify imufused 2>&1)" ] && ! ct test -e /dev/gpiochip0; then
  ok "/etc/imufuse/imufused.conf as installed (dpkg --verify clean), no /dev/gpiochip0; ExecStart: $(show imufused.service ExecStart | sed -n 's/.*argv\[\]=\([^;]*\);.*/\1/p')"
else
  bad "the shipped config differs from the package's or /dev/gpiochip0 exists: $(ct dpkg --verify imufused 2>&1)"
fi
ct systemctl reset-failed imufused.service 2>/dev/null
restarts0=$(show imufused.service NRestarts)
c=$(cursor)
ct systemctl start imufused.socket
fix_re='acquisition\.gpio\.chip'
reload_re='systemctl reload imufused'
st=0; out=$(ct imufuse status 2>&1) || st=$?
if [ "$st" -ne 0 ] && grep -Eq "$fix_re" <<<"$out" && grep -q "$reload_re" <<<"$out"; then
  ok "imufuse status: exit $st, names the key and the fix: $(tr '\n' ' ' <<<"$out")"
else
  bad "imufuse status on the unconfigured daemon: exit $st: $(tr '\n' ' ' <<<"$out") (expected non-zero, '$fix_re' and '$reload_re')"
fi
wait_for 15 eval '[ "$(show imufused.service ActiveState)/$(show imufused.service SubState)" = active/running ] || [ "$(show imufused.service ActiveState)" = failed ]'
standby_main=$(show imufused.service MainPID)
active=$(show imufused.service ActiveState)/$(show imufused.service SubState)
status_text=$(show imufused.service StatusText)
if [ "$active" = active/running ] && { [[ "$status_text" == "not configured:"* ]] || grep -Eq "$fix_re" <<<"$status_text"; }; then
  ok "standby: imufused.service $active (READY=1), STATUS=\"$status_text\""
else
  bad "standby: imufused.service $active, STATUS=\"$status_text\", exit status $(show imufused.service ExecMainStatus); journal: $(journal_since "$c" | tail -n 4 | tr '\n' ';')"
fi
commands=('{"cmd":"status"}' '{"cmd":"get"}' '{"cmd":"watch","format":"json"}' '{"cmd":"set","gyro_bandwidth":5}')
st=0; out=$(ct nspawn_client /run/imufuse/imufused.sock "${commands[@]}" 2>&1) || st=$?
n=$fail
if [ "$st" -eq 2 ]; then
  bad "standby: no connection: $out"
else
  head -n 1 <<<"$out" | grep -q '"class":"VERSION"' || bad "standby: the greeting is not VERSION: $(head -n 1 <<<"$out")"
  i=1
  for cmd in "${commands[@]}"; do
    i=$((i + 1))
    line=$(sed -n "${i}p" <<<"$out")
    grep -q '"class":"ERROR"' <<<"$line" && grep -Eq "$fix_re" <<<"$line" && grep -q "$reload_re" <<<"$line" ||
      bad "standby: $cmd answered with '$line' (expected an ERROR naming '$fix_re' and '$reload_re')"
  done
fi
okif "$n" "standby, raw protocol: the VERSION greeting, then an ERROR naming the key and the fix for each of ${#commands[@]} commands: $(sed -n 2p <<<"$out")"
# More connections, over more than two watchdog periods.
for _ in 1 2 3 4 5; do
  as tester imufuse status >/dev/null 2>&1
  ct nspawn_client /run/imufuse/imufused.sock '{"cmd":"status"}' >/dev/null 2>&1
  sleep 1.3
done
n=$fail
[ "$(show imufused.service ActiveState)" = active ] || bad "standby: the service is $(show imufused.service ActiveState) after 11 more connections over 6.5 s"
[ "$(show imufused.service MainPID)" = "$standby_main" ] || bad "standby: MainPID $(show imufused.service MainPID), was $standby_main"
[ "$(show imufused.service NRestarts)" = "$restarts0" ] || bad "standby: NRestarts $(show imufused.service NRestarts), was $restarts0"
[ "$(show imufused.socket ActiveState)" = active ] || bad "standby: imufused.socket is $(show imufused.socket ActiveState)"
state=$(ct systemctl is-system-running 2>&1)
[ "$state" = running ] || bad "standby: systemctl is-system-running says $state"
failed=$(ct systemctl --failed --plain --no-legend 2>&1 | grep imufuse)
[ -z "$failed" ] || bad "standby: systemctl --failed: $failed"
okif "$n" "standby over 11 more connections and 6.5 s (WatchdogSec=$(show imufused.service WatchdogUSec)): same MainPID, NRestarts $restarts0, socket active, system $state, nothing failed"
write_sim_config 10.0
c=$(cursor)
st=0; out=$(ct systemctl reload imufused.service 2>&1) || st=$?
wait_for 15 eval '[[ "$(show imufused.service StatusText)" != "not configured"* ]] && ct imufuse status >/dev/null 2>&1'
if [ "$st" -eq 0 ] && [ "$(show imufused.service MainPID)" = "$standby_main" ] &&
   [ "$(show imufused.service ActiveState)" = active ] && ct imufuse status 2>&1 | grep -q '^ *backend *sim'; then
  ok "a sim config and systemctl reload: up with the same MainPID $standby_main, STATUS=\"$(show imufused.service StatusText)\", imufuse status works"
else
  bad "after writing a sim config, systemctl reload: exit $st $out; MainPID $(show imufused.service MainPID) (was $standby_main), $(show imufused.service ActiveState), STATUS=\"$(show imufused.service StatusText)\"; $(ct imufuse status 2>&1 | head -n 2 | tr '\n' ' ')"
fi
ct systemctl stop imufused.service imufused.socket
ct systemctl reset-failed imufused.service imufused.socket 2>/dev/null

# --- 8. exit 78 without --standby-on-error ------------------------------------------------------------------
section "8. exit 78 without --standby-on-error"
ct cp /root/imufused.conf.shipped /etc/imufuse/imufused.conf
ct mkdir -p /etc/systemd/system/imufused.service.d
printf '[Service]\nExecStart=\nExecStart=/usr/sbin/imufused\n' |
  ct sh -c 'cat > /etc/systemd/system/imufused.service.d/50-test-no-standby.conf'
ct systemctl daemon-reload
c=$(cursor)
ct systemctl start imufused.socket
ct systemctl start imufused.service >/dev/null 2>&1
wait_for 15 eval '[ "$(show imufused.service ActiveState)" = failed ]'
sleep 3  # RestartSec=2s: a restart would have come by now
st=$(show imufused.service ExecMainStatus)
if [ "$(show imufused.service ActiveState)" = failed ] && [ "$st" = 78 ] && [ "$(show imufused.service NRestarts)" = 0 ]; then
  ok "shipped config without --standby-on-error: failed, exit status 78, not restarted (RestartPreventExitStatus=$(show imufused.service RestartPreventExitStatus)): $(daemon_since "$c" | head -n 1)"
else
  bad "without --standby-on-error: $(show imufused.service ActiveState), exit status $st, NRestarts $(show imufused.service NRestarts)"
fi
ct rm /etc/systemd/system/imufused.service.d/50-test-no-standby.conf
ct systemctl stop imufused.socket
ct systemctl reset-failed imufused.service imufused.socket 2>/dev/null
ct systemctl daemon-reload

# --- 9. realtime: LimitRTPRIO, LimitMEMLOCK, SCHED_FIFO -------------------------------------------------------
section "9. realtime"
unit_limits="LimitRTPRIO=$(show imufused.service LimitRTPRIO) LimitMEMLOCK=$(show imufused.service LimitMEMLOCK)"
pid1_limits=$(ct grep -E '^Max (realtime priority|locked memory)' /proc/1/limits | tr -s ' ' | tr '\n' ';')
echo "    unit: $unit_limits; the daemon's /proc/MAINPID/limits: $(tr '\n' ';' <<<"$limits")"
echo "    the container's PID 1: $pid1_limits; the daemon's start line: ${start_line:-none}"
rt_ok=0
grep -q '^Max realtime priority 90 90' <<<"$limits" && grep -q '^Max locked memory unlimited unlimited' <<<"$limits" && rt_ok=1
if [ "$rt_ok" -eq 1 ]; then
  if grep -q 'acquisition thread CPU [0-9-]*, SCHED_FIFO 50;' <<<"$start_line"; then
    ok "LimitRTPRIO=90 and LimitMEMLOCK=infinity in force, and the acquisition thread got SCHED_FIFO 50 through them"
  else
    bad "the limits are in force but the daemon did not get SCHED_FIFO 50: $start_line"
  fi
elif [ "$can_raise_limits" -eq 1 ]; then
  bad "LimitRTPRIO/LimitMEMLOCK not in force although this host has CAP_SYS_RESOURCE: $(tr '\n' ';' <<<"$limits")"
else
  note "LimitRTPRIO=90 and LimitMEMLOCK=infinity cannot take effect here: raising a hard limit needs CAP_SYS_RESOURCE, which this host's root lacks (CapBnd $host_caps), so neither nspawn's --rlimit=RTPRIO=95 --rlimit=MEMLOCK=infinity nor the container's systemd can lift the kernel defaults its PID 1 has ($pid1_limits); the daemon got $(tr '\n' ';' <<<"$limits") and fell back to normal scheduling"
fi
# The same daemon with the privileges the limits stand for, from a drop-in:
# does it make both threads SCHED_FIFO and lock its memory?
printf '[Service]\nCapabilityBoundingSet=CAP_SYS_NICE CAP_IPC_LOCK\nAmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK\n' |
  ct sh -c 'cat > /etc/systemd/system/imufused.service.d/50-test-realtime.conf'
write_sim_config 10.0
ct systemctl daemon-reload
c=$(cursor)
ct systemctl start imufused.socket imufused.service
main=$(show imufused.service MainPID)
if [ "$(show imufused.service ActiveState)" = active ] && [ "$main" != 0 ]; then
  line=$(journal_since "$c" | grep -m1 'SCHED_FIFO [0-9]*;')
  sched=$(ct sh -c 'for t in /proc/$1/task/*; do printf "%s:%s " "$(cat $t/comm)" "$(chrt -p ${t##*/} | sed -n "s/.*policy: SCHED_//p; s/.*priority: //p" | tr "\n" "/")"; done' sh "$main")
  vmlck=$(ct awk '/^VmLck/ { print $2 }' "/proc/$main/status")
  warned=$(journal_since "$c" | grep -E 'mlockall failed|SCHED_FIFO not permitted')
  if grep -q 'SCHED_FIFO 50; I/O thread CPU [0-9-]*, SCHED_FIFO 40' <<<"$line" && grep -q 'imufused-rt:FIFO/50/' <<<"$sched" &&
     [ "$(grep -o 'FIFO/' <<<"$sched" | wc -l)" -ge 2 ] && [ "${vmlck:-0}" -gt 0 ] && [ -z "$warned" ]; then
    ok "with CAP_SYS_NICE and CAP_IPC_LOCK (drop-in, test only): threads $sched; VmLck $vmlck kB; \"${line#*: }\""
  else
    bad "with CAP_SYS_NICE and CAP_IPC_LOCK: threads $sched; VmLck ${vmlck:-?} kB; $line; $warned"
  fi
else
  bad "the service with the realtime drop-in did not start: $(journal_since "$c" | tail -n 4 | tr '\n' ';')"
fi
ct rm /etc/systemd/system/imufused.service.d/50-test-realtime.conf
ct systemctl daemon-reload

# --- 10. DDS: the sandbox keeps the network out, the shipped drop-in lets it in ---------------------------
# (The container has only lo: --private-network.)
section "10. DDS"
{ sim_config 10.0; printf '\n[dds]\nenabled = true\ndomain_id = 231\n'; } | ct sh -c 'cat > /etc/imufuse/imufused.conf'
printf '<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General></Domain></CycloneDDS>\n' |
  ct sh -c 'cat > /etc/imufuse/cyclonedds.xml'
printf '[Service]\nEnvironment=CYCLONEDDS_URI=file:///etc/imufuse/cyclonedds.xml\n' |
  ct sh -c 'cat > /etc/systemd/system/imufused.service.d/60-test-cyclonedds.conf'
ct systemctl daemon-reload
c=$(cursor)
ct systemctl restart imufused.socket imufused.service >/dev/null 2>&1
if wait_for 15 eval 'daemon_since "$c" | grep -q "dds: cannot join DDS domain 231"'; then
  ok "[dds] under the default sandbox: refused with the reason: $(daemon_since "$c" | grep -m1 'dds: cannot join' | cut -c1-160)..."
else
  bad "[dds] under the default sandbox: no 'dds: cannot join' in the journal: $(daemon_since "$c" | tail -n 3 | tr '\n' ';')"
fi
dds_written() { ct imufuse status --json 2>/dev/null | sed -n 's/.*"dds":{[^}]*"written":\([0-9]*\).*/\1/p'; }
if ct test -f /usr/share/doc/imufused/examples/imufused-dds.conf; then
  ct install -D -m 644 /usr/share/doc/imufused/examples/imufused-dds.conf /etc/systemd/system/imufused.service.d/dds.conf
  ct systemctl daemon-reload
  c=$(cursor)
  ct systemctl restart imufused.service >/dev/null 2>&1
  wait_for 15 eval '[ -n "$(dds_written)" ]'
  w1=$(dds_written); sleep 1; w2=$(dds_written)
  errors=$(ct imufuse status --json 2>/dev/null | sed -n 's/.*"dds":{[^}]*"write_errors":\([0-9]*\).*/\1/p')
  if [ -n "$w1" ] && [ -n "$w2" ] && [ "$w2" -gt "$w1" ] && [ "$errors" = 0 ] && [ "$(show imufused.service ActiveState)" = active ]; then
    ok "with the shipped drop-in (PrivateNetwork=no, AF_INET): publishing, $((w2 - w1)) samples written in 1 s, no write error; $(daemon_since "$c" | grep -m1 'publishing to ROS 2' | cut -c1-120)"
  else
    bad "with the drop-in: written $w1 then $w2, write_errors '$errors', $(show imufused.service ActiveState); $(daemon_since "$c" | tail -n 3 | tr '\n' ';')"
  fi
  ct rm /etc/systemd/system/imufused.service.d/dds.conf
else
  bad "the package has no /usr/share/doc/imufused/examples/imufused-dds.conf"
fi
ct rm /etc/systemd/system/imufused.service.d/60-test-cyclonedds.conf
write_sim_config 10.0
ct systemctl daemon-reload

# --- purge, poweroff ----------------------------------------------------------------------------------------
section "purge under systemd, poweroff"
ct systemctl restart imufused.socket imufused.service
ct imufuse status >/dev/null 2>&1
st=0; out=$(ct dpkg --purge imufused imufuse-tools 2>&1) || st=$?
if [ "$st" -eq 0 ] && [ -z "$(daemons)" ] && [ "$(show imufused.socket LoadState)" = not-found ] &&
   [ "$(show imufused.service LoadState)" = not-found ] && ! ct test -e /run/imufuse; then
  ok "dpkg --purge with both units running: stopped, both units gone, no process, /run/imufuse removed; the user imufuse: $(ct getent passwd imufuse >/dev/null && echo kept || echo removed)"
else
  bad "dpkg --purge: exit $st $(tail -n 3 <<<"$out" | tr '\n' ' '); processes $(daemons | tr '\n' ' '), socket unit $(show imufused.socket LoadState), $(ct ls -d /run/imufuse 2>&1)"
fi
ct systemctl --no-block poweroff >/dev/null 2>&1
if wait_for 30 eval '! kill -0 "$nspawn_pid" 2>/dev/null'; then
  wait "$nspawn_pid"; st=$?
  [ "$st" -eq 0 ] && ok "systemctl poweroff: the container is gone, systemd-nspawn exit 0" ||
    bad "systemd-nspawn exit $st after poweroff: $(tail -n 5 "$work/nspawn.log")"
else
  bad "the container did not power off within 30 s"
fi

trap - EXIT
cleanup_run "$work"
n=$fail
[ -e "$work" ] && bad "$work is left"
while read -r cg; do [ -d "$cg" ] && bad "cgroup $cg is left"; done < <(cgroups_of_self | sed "s|/*\$|/$machine|")
grep -q " $work/root " /proc/self/mountinfo && bad "$work/root is still mounted"
okif "$n" "cleaned up: no mount, cgroup or file of the run left ($(( $(date +%s) - t0 )) s in all)"
[ "$fail" -eq 0 ] && echo "nspawn test: all checks passed" || echo "nspawn test: $fail checks failed"
[ "$fail" -eq 0 ]
