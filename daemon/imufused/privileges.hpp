// What imufused does when started by hand as root (issue 12). The service
// runs it as its own user (User=imufuse); a root started from a shell would
// otherwise serve a world-connectable socket and parse every client's JSON
// with every privilege there is. So, as root, the daemon opens its devices
// (the one thing root is needed for), binds its socket and applies
// socket.group, then becomes daemon.user for good; or it runs as root only
// when told to (--allow-root); or it refuses (exit 78). Not root: nothing
// here does anything.
//
// Paired steps, in the daemon's start-up order:
//   privileges_plan()     decides, before anything is touched (main);
//   privileges_prepare()  before the daemon claims its paths: makes the
//                         directories they live in for the user, as
//                         systemd's RuntimeDirectory= does for the service;
//   privileges_drop()     once the devices are open and the socket is bound.
#pragma once

#include <sys/types.h>

#include <string>

#include "daemon_config.hpp"

namespace imufuse::daemon {

struct PrivilegePlan {
  enum class Kind {
    NotRoot,   // started unprivileged: nothing to do
    StayRoot,  // root, with --allow-root
    Drop,      // root: become `user` after start-up
  };
  Kind kind = Kind::NotRoot;
  // Drop: the account, as the password database had it at start.
  std::string user;
  uid_t uid = 0;
  gid_t gid = 0;  // its primary group
};

// Decides from the effective uid, daemon.user and --allow-root. Throws
// config::ConfigError (exit 78) naming the fix when root has no user to
// become: a daemon that cannot drop must not start.
PrivilegePlan privileges_plan(const config::DaemonConfig& config, bool allow_root);

// Drop only: makes the missing directories of the socket's (unless systemd
// passed the socket) and the mirror's paths, owned by the user, and checks
// that those already there are writable for it, since the user must later
// create and remove files in them. Throws std::runtime_error naming the key.
void privileges_prepare(const PrivilegePlan& plan, const config::DaemonConfig& config);

// Drop: hands the files made as root (the bound socket, keeping the group
// socket.group gave it, and the lock files) to the user, raises
// RLIMIT_RTPRIO and RLIMIT_MEMLOCK so that SCHED_FIFO and mlockall keep
// working, then initgroups, setgid, setuid, each checked, and checks that
// root cannot be regained. Throws std::runtime_error. StayRoot: the one
// warning. NotRoot: nothing.
void privileges_drop(const PrivilegePlan& plan, const config::DaemonConfig& config, bool socket_activated);

}  // namespace imufuse::daemon
