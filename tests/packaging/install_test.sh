#!/bin/bash
# The install test (issue 5), as root on this machine:
#   dpkg -i the three packages; check the file list, the conffile, the user and
#   groups, the enabled units; run the installed /usr/sbin/imufused --simulate
#   as the imufuse user on a temporary socket and mirror; query it with the
#   installed `imufuse status`; build a C client against libimufuse-dev with
#   `pkg-config --cflags imufuse` and read one binary frame; then purge and show
#   that nothing of the packages is left but the system user and its groups.
#   The units under a real systemd: nspawn_test.sh (packaging.debs.nspawn).
# The machine ends as it started, also when a check fails: the EXIT trap stops
# the daemon, purges the packages, removes the account and any group the
# installation created, and the end compares /etc/passwd, group, shadow,
# gshadow and the systemd enablement state with their state before.
# Skips (exit 77) when not root, or when imufuse is installed or has an
# account here already: the test must not remove what it did not add.
#   install_test.sh DEB_DIR SOURCE_DIR
set -uo pipefail
debs=$1 src=$2
pkgs="imufused imufuse-tools libimufuse-dev"

skip() { echo "SKIP: $*"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "the install test needs root (dpkg -i)"

# While the packages are installed, this file records what the test must undo,
# so that a run killed before its cleanup (a ctest timeout sends SIGKILL) is
# cleaned up by the next run.
marker=/var/tmp/imufuse-install-test.state
daemon_pid= tmp= had_gpio=1 had_i2c=1

installed() { dpkg-query -W -f='${db:Status-Status}' "$1" 2>/dev/null | grep -qv '^not-installed$'; }
cleanup() {
  if [ -n "$daemon_pid" ] && [ "$(cat "/proc/$daemon_pid/comm" 2>/dev/null)" = imufused ]; then
    kill -TERM "$daemon_pid"; sleep 1; kill -KILL "$daemon_pid" 2>/dev/null
  fi
  for p in $pkgs; do
    if installed "$p"; then
      echo "cleanup: purging $p"
      dpkg --purge "$p" >/dev/null 2>&1 || echo "cleanup: dpkg --purge $p failed"
    fi
  done
  getent passwd imufuse >/dev/null && { echo "cleanup: removing the user imufuse"; userdel imufuse; }
  for g in imufuse imufuse-admin; do
    getent group "$g" >/dev/null && { echo "cleanup: removing the group $g"; groupdel "$g"; }
  done
  # gpio and i2c are shared groups: the package leaves them on purge (other
  # software may use them); the test takes back the ones it caused.
  [ "$had_gpio" -eq 0 ] && getent group gpio >/dev/null && { echo "restore: removing the group gpio the install created"; groupdel gpio; }
  [ "$had_i2c" -eq 0 ] && getent group i2c >/dev/null && { echo "restore: removing the group i2c the install created"; groupdel i2c; }
  [ -n "$tmp" ] && rm -rf "$tmp"
  rm -f "$marker"
}

if [ -f "$marker" ]; then
  echo "a previous run of this test was killed before its cleanup; cleaning up after it: $(cat "$marker")"
  # shellcheck disable=SC1090
  . "$marker"
  cleanup
fi
for p in $pkgs; do
  installed "$p" && skip "$p is installed on this machine already; not touching it"
done
getent passwd imufuse >/dev/null && skip "a user imufuse exists already"
for g in imufuse imufuse-admin; do
  getent group "$g" >/dev/null && skip "a group $g exists already"
done
for p in $pkgs; do
  ls "$debs/${p}_"*.deb >/dev/null 2>&1 || { echo "FAIL: no $p .deb in $debs (did packaging.build_debs run?)"; exit 1; }
done

state_files="/etc/passwd /etc/group /etc/shadow /etc/gshadow"
snapshot() {  # what must be the same before and after
  for f in $state_files; do [ -f "$f" ] && { echo "== $f"; cat "$f"; }; done
  echo "== enablement"
  find /etc/systemd/system /var/lib/systemd/deb-systemd-helper-enabled \
       /var/lib/systemd/deb-systemd-helper-masked -name '*imufuse*' 2>/dev/null | sort
}
before=$(snapshot)
had_gpio=0 had_i2c=0
getent group gpio >/dev/null && had_gpio=1
getent group i2c >/dev/null && had_i2c=1

fail=0
bad() { echo "FAIL: $*"; fail=$((fail + 1)); }
ok() { echo "ok  $*"; }
# okif N TEXT: ok TEXT when no check failed since the count was N.
okif() { [ "$fail" -eq "$1" ] && ok "$2"; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/imufuse-install.XXXXXX")
chmod 0755 "$tmp"
trap cleanup EXIT
trap 'exit 1' INT TERM
echo "had_gpio=$had_gpio had_i2c=$had_i2c tmp=$tmp" > "$marker"

# --- install -----------------------------------------------------------------
deb_files=$(for p in $pkgs; do ls "$debs/${p}_"*.deb; done)
# shellcheck disable=SC2086
if out=$(dpkg -i $deb_files 2>&1); then
  ok "dpkg -i $(for f in $deb_files; do basename "$f"; done | tr '\n' ' ')"
else
  printf '%s\n' "$out"
  echo "FAIL: dpkg -i failed"
  exit 1
fi

# --- file list ---------------------------------------------------------------
expect_imufused="/etc/imufuse/imufused.conf
/lib/systemd/system/imufused.service
/lib/systemd/system/imufused.socket
/lib/udev/rules.d/60-imufuse.rules
/usr/lib/sysusers.d/imufused.conf
/usr/sbin/imufused
/usr/share/man/man5/imufused.conf.5.gz
/usr/share/man/man8/imufused.8.gz"
expect_imufuse_tools="/usr/bin/imufuse
/usr/share/man/man1/imufuse.1.gz"
expect_libimufuse_dev="/usr/include/imufuse/protocol.h
/usr/share/pkgconfig/imufuse.pc"
all_files=""
for p in $pkgs; do
  var=expect_${p//-/_}
  # Files only (directories are shared); /usr/share/doc/PKG/ may hold anything.
  actual=$(dpkg -L "$p" | while read -r f; do [ -d "$f" ] || echo "$f"; done |
           grep -v "^/usr/share/doc/$p/" | sort)
  expected=$(sort <<<"${!var}")
  if [ "$actual" = "$expected" ]; then
    ok "$p installs exactly: $(tr '\n' ' ' <<<"$expected")"
  else
    bad "$p file list differs (< expected, > installed):"; diff <(echo "$expected") <(echo "$actual")
  fi
  [ -f "/usr/share/doc/$p/copyright" ] || bad "$p has no /usr/share/doc/$p/copyright"
  all_files="$all_files $(dpkg -L "$p" | tr '\n' ' ')"
done

# --- the DDS library: the daemon's dependency, exactly when it links it ----------
# (docs/packaging.md: the build profile pkg.imufuse.nodds leaves DDS out.)
depends_of() { dpkg-deb -f "$(ls "$debs/${1}_"*.deb)" Depends; }
if readelf -d /usr/sbin/imufused | grep -q 'NEEDED.*libddsc'; then
  if grep -q libddsc <<<"$(depends_of imufused)"; then
    ok "imufused links Cyclone DDS and depends on it: $(depends_of imufused | tr ',' '\n' | grep libddsc | tr -d ' ')"
  else
    bad "imufused links libddsc but does not depend on it: $(depends_of imufused)"
  fi
  /usr/sbin/imufused --version | grep -q "with the DDS publisher" || bad "imufused --version: $(/usr/sbin/imufused --version)"
else
  grep -q libddsc <<<"$(depends_of imufused)" && bad "imufused depends on libddsc without linking it"
  ok "imufused is built without DDS and does not depend on it"
fi
for p in imufuse-tools libimufuse-dev; do
  grep -q libddsc <<<"$(depends_of "$p")" && bad "$p depends on libddsc: only the daemon publishes"
done

# --- conffile ----------------------------------------------------------------
conffiles=$(dpkg-query -W -f='${Conffiles}\n' imufused | sed '/^$/d')
if grep -q '^ /etc/imufuse/imufused.conf [0-9a-f]\{32\}$' <<<"$conffiles" &&
   [ "$(awk '{print $1}' <<<"$conffiles" | sort | tr '\n' ' ')" = "/etc/imufuse/imufused.conf " ]; then
  sum=$(awk '{print $2}' <<<"$conffiles")
  [ "$(md5sum < /etc/imufuse/imufused.conf | cut -d' ' -f1)" = "$sum" ] || bad "the conffile's md5sum differs from dpkg's"
  cmp -s /etc/imufuse/imufused.conf "$src/etc/imufused.conf" || bad "/etc/imufuse/imufused.conf is not etc/imufused.conf"
  ok "the one conffile is /etc/imufuse/imufused.conf, as etc/imufused.conf"
else
  bad "conffiles of imufused: $conffiles"
fi
if out=$(/usr/sbin/imufused --check-config 2>&1); then ok "installed config: $out"; else bad "imufused --check-config: $out"; fi

# --- user and groups -----------------------------------------------------------
IFS=: read -r _ _ uid gid _ home shell <<<"$(getent passwd imufuse)"
if [ -n "${uid:-}" ] && [ "$uid" -lt 1000 ] && [ "$shell" = /usr/sbin/nologin ]; then
  ok "user imufuse: system uid $uid, home $home, shell $shell"
else
  bad "user imufuse: $(getent passwd imufuse)"
fi
[ "$(getent group imufuse | cut -d: -f3)" = "${gid:-x}" ] || bad "imufuse's primary group is not the group imufuse"
n=$fail
for g in imufuse-admin gpio i2c; do getent group "$g" >/dev/null || bad "no group $g"; done
groups=$(id -nG imufuse)
for g in gpio i2c; do grep -qw "$g" <<<"$groups" || bad "imufuse is not in group $g ($groups)"; done
okif "$n" "groups: imufuse ($gid), imufuse-admin, gpio, i2c; imufuse is in: $groups"

# --- units -----------------------------------------------------------------------
if out=$(systemd-analyze verify --man=no /lib/systemd/system/imufused.socket /lib/systemd/system/imufused.service 2>&1) &&
   [ -z "$out" ]; then
  ok "systemd-analyze verify --man=no on the installed units: clean"
else
  bad "systemd-analyze verify on the installed units: $out"
fi
n=$fail
for link in /etc/systemd/system/sockets.target.wants/imufused.socket \
            /etc/systemd/system/multi-user.target.wants/imufused.service; do
  [ -L "$link" ] || bad "$link is not there: the unit is not enabled"
done
okif "$n" "imufused.socket (sockets.target) and imufused.service (multi-user.target) enabled"

# --- the installed daemon, as its user ------------------------------------------------
run=$tmp/run
mkdir "$run" && chown imufuse:imufuse "$run"
as_imufuse() { setpriv --reuid=imufuse --regid=imufuse --init-groups -- "$@"; }
# Without sensors: the fresh-install failure (no GPIO chip on a CI machine).
if ! ls /dev/gpiochip* >/dev/null 2>&1; then
  status=0
  out=$(as_imufuse timeout 20 /usr/sbin/imufused --socket "$run/s0" --mirror "$run/iio0" 2>&1 >/dev/null) || status=$?
  if [ "$status" -eq 78 ] && [ "$(wc -l <<<"$out")" -eq 1 ] && grep -q '^<3>imufused: acquisition\.gpio\.' <<<"$out"; then
    ok "fresh install, no sensors: exit 78, one line: $out"
  else
    bad "fresh install, no sensors: exit $status: $out"
  fi
fi
# (setpriv execs the daemon: $! is the daemon itself.)
setpriv --reuid=imufuse --regid=imufuse --init-groups -- \
  /usr/sbin/imufused --simulate --socket "$run/imufused.sock" --mirror "$run/iio" 2>"$run/log" &
daemon_pid=$!
echo "daemon_pid=$daemon_pid" >> "$marker"
for _ in $(seq 100); do [ -S "$run/imufused.sock" ] && break; sleep 0.1; done
if out=$(timeout 10 /usr/bin/imufuse status --socket "$run/imufused.sock" 2>&1) && grep -q 'backend *sim' <<<"$out"; then
  ok "installed imufuse status on the installed daemon:"; sed 's/^/      /' <<<"$out" | head -n 11
else
  bad "imufuse status: $out; daemon log: $(cat "$run/log")"
fi
if [ "$(cat "$run/iio/iio:device0/name" 2>/dev/null)" = imufuse ]; then
  ok "mirror: $run/iio/iio:device0/name is imufuse, $(ls "$run/iio" | wc -l) devices"
else
  bad "no mirror under $run/iio"
fi

# --- a C client against libimufuse-dev --------------------------------------------------------
if [ "$(pkg-config --modversion imufuse 2>&1)" = "$(dpkg-query -W -f='${Version}' libimufuse-dev)" ]; then
  cflags=$(pkg-config --cflags imufuse)
  # shellcheck disable=SC2086
  if out=$(cc -std=c11 -Wall -Wextra -Werror -pedantic $cflags "$src/tests/packaging/read_one_frame.c" -o "$tmp/client" 2>&1); then
    ok "C client built: cc -std=c11 \$(pkg-config --cflags imufuse) (= '$cflags'), $(wc -l < "$src/tests/packaging/read_one_frame.c") lines"
    if out=$(timeout 10 "$tmp/client" "$run/imufused.sock" 2>&1); then
      ok "C client read one binary frame, imufuse_frame_check ok: $out"
    else
      bad "C client: $out"
    fi
  else
    bad "C client does not build against the installed header: $out"
  fi
else
  bad "pkg-config imufuse: $(pkg-config --modversion imufuse 2>&1)"
fi

status=0
kill -TERM "$daemon_pid"; wait "$daemon_pid" || status=$?
daemon_pid=
if [ "$status" -eq 0 ] && [ ! -e "$run/imufused.sock" ] && [ ! -e "$run/iio" ]; then
  ok "SIGTERM: exit 0, socket and mirror removed"
else
  bad "SIGTERM: exit $status; left: $(ls "$run")"
fi

# --- purge -------------------------------------------------------------------------------
# System users stay on purge (Debian practice): the account, both groups, their ids and a
# membership of imufuse-admin are all as before. (The cleanup then removes them, as this
# test made them.)
gpasswd -a imufuse imufuse-admin >/dev/null
ids_before="$(getent passwd imufuse) $(getent group imufuse) $(getent group imufuse-admin)"
# shellcheck disable=SC2086
if out=$(dpkg --purge $pkgs 2>&1); then ok "dpkg --purge $pkgs"; else bad "dpkg --purge: $out"; fi
for p in $pkgs; do
  st=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || echo not-installed)
  [ "$st" = not-installed ] || bad "$p is $st after purge"
done
left=""
for f in $all_files /run/imufuse; do
  [ "$f" = /. ] && continue
  if [ -d "$f" ]; then
    # A directory still there must belong to another package (/usr/share/man/man8, ...).
    [ -n "$(dpkg -S "$f" 2>/dev/null)" ] || left="$left $f"
  elif [ -e "$f" ] || [ -L "$f" ]; then
    left="$left $f"
  fi
done
if [ -z "$left" ]; then ok "no file or directory of the packages is left"; else bad "left after purge:$left"; fi
n=$fail
ids_after="$(getent passwd imufuse) $(getent group imufuse) $(getent group imufuse-admin)"
[ "$ids_after" = "$ids_before" ] || bad "purge changed the system user or groups: before '$ids_before', after '$ids_after'"
case $(getent group imufuse-admin) in *:imufuse|*:imufuse,*|*,imufuse|*,imufuse,*) ;; *) bad "purge took imufuse out of imufuse-admin" ;; esac
okif "$n" "purge left the user imufuse, the groups imufuse and imufuse-admin and the membership as they were: $ids_after"

trap - EXIT
cleanup
after=$(snapshot)
if [ "$before" = "$after" ]; then
  ok "the machine is as it started: $state_files and the systemd enablement state unchanged"
else
  bad "the machine differs from before the test (< before, > after):"
  diff <(echo "$before") <(echo "$after")
fi
[ "$fail" -eq 0 ] && echo "install test: all checks passed" || echo "install test: $fail checks failed"
[ "$fail" -eq 0 ]
