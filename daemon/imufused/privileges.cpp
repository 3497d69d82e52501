#include "privileges.hpp"

#include <grp.h>
#include <pwd.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "log.hpp"
#include "path_lock.hpp"

namespace imufuse::daemon {

namespace fs = std::filesystem;

namespace {

std::string errno_text() { return std::strerror(errno); }

// The user's groups as initgroups() will set them: the primary one and
// every group the database lists it in.
std::vector<gid_t> groups_of(const PrivilegePlan& plan) {
  int n = 32;
  std::vector<gid_t> groups(static_cast<std::size_t>(n));
  if (getgrouplist(plan.user.c_str(), plan.gid, groups.data(), &n) < 0) {
    groups.resize(static_cast<std::size_t>(n));  // n is now the real count
    if (getgrouplist(plan.user.c_str(), plan.gid, groups.data(), &n) < 0) n = 0;
  }
  groups.resize(static_cast<std::size_t>(n));
  if (std::find(groups.begin(), groups.end(), plan.gid) == groups.end()) groups.push_back(plan.gid);
  return groups;
}

// Whether the user may create and remove entries in a directory, by the
// mode bits in the kernel's order (owner, else group, else others). ACLs
// are not consulted: a directory only an ACL opens is refused with a
// message saying what to change, which is better than failing half way.
bool writable_for(const struct stat& st, const PrivilegePlan& plan, const std::vector<gid_t>& groups) {
  constexpr mode_t kUser = S_IWUSR | S_IXUSR, kGroup = S_IWGRP | S_IXGRP, kOther = S_IWOTH | S_IXOTH;
  if (st.st_uid == plan.uid) return (st.st_mode & kUser) == kUser;
  if (std::find(groups.begin(), groups.end(), st.st_gid) != groups.end()) return (st.st_mode & kGroup) == kGroup;
  return (st.st_mode & kOther) == kOther;
}

[[noreturn]] void fail_not_writable(const char* key, const fs::path& dir, const PrivilegePlan& plan) {
  throw std::runtime_error(std::string(key) + ": " + dir.string() + " is not writable for user '" + plan.user +
                           "' (uid " + std::to_string(plan.uid) +
                           "), which imufused becomes after start-up; chown it to that user, or remove it so "
                           "that imufused makes it, or pass --allow-root");
}

// `dir` and its missing parents, made 0755 and given to the user as they
// are made (what RuntimeDirectory= does for the service, for a root that
// starts the daemon by hand on the default /run/imufuse); a `dir` already
// there must be writable for the user.
void directory_prepare(const PrivilegePlan& plan, const std::vector<gid_t>& groups, const fs::path& dir,
                       const char* key) {
  std::vector<fs::path> missing;
  fs::path p = dir;
  struct stat st{};
  while (::stat(p.c_str(), &st) != 0) {
    if (errno != ENOENT) throw std::runtime_error(std::string(key) + ": " + p.string() + ": " + errno_text());
    missing.push_back(p);
    if (!p.has_parent_path() || p.parent_path() == p) break;
    p = p.parent_path();
  }
  if (missing.empty()) {
    if (!S_ISDIR(st.st_mode)) throw std::runtime_error(std::string(key) + ": " + dir.string() + " is not a directory");
    if (!writable_for(st, plan, groups)) fail_not_writable(key, dir, plan);
    return;
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (::mkdir(it->c_str(), 0755) != 0) {
      if (errno != EEXIST)
        throw std::runtime_error(std::string(key) + ": cannot make " + it->string() + ": " + errno_text());
      continue;  // made by someone else meanwhile: not ours to give away
    }
    if (::chown(it->c_str(), plan.uid, plan.gid) != 0)
      throw std::runtime_error(std::string(key) + ": cannot give " + it->string() + " to user '" + plan.user +
                               "': " + errno_text());
  }
  if (::stat(dir.c_str(), &st) != 0 || !writable_for(st, plan, groups)) fail_not_writable(key, dir, plan);
}

// The directory a path's entry and its lock file (PathLock) live in.
fs::path directory_of(const std::string& path) {
  const fs::path lock = fs::absolute(PathLock::lock_path_for(path));
  return lock.parent_path();
}

// Raises a soft limit to `wanted` (and the hard one, if it is lower): the
// limits outlive setuid, and without them an unprivileged process gets no
// SCHED_FIFO (RLIMIT_RTPRIO, default 0) and cannot lock a daemon's worth of
// memory (RLIMIT_MEMLOCK, default 8 MiB). Without CAP_SYS_RESOURCE the hard
// limit stays; the soft one then goes as far as it allows, and the
// acquisition thread falls back with its usual warning.
void rlimit_raise(int resource, rlim_t wanted, const char* name, const char* key) {
  const auto below = [](rlim_t have, rlim_t want) {
    return have != RLIM_INFINITY && (want == RLIM_INFINITY || have < want);
  };
  rlimit r{};
  if (::getrlimit(resource, &r) != 0) {
    log_warning("%s: getrlimit(%s): %s", key, name, std::strerror(errno));
    return;
  }
  if (!below(r.rlim_cur, wanted)) return;
  rlimit raised{wanted, below(r.rlim_max, wanted) ? wanted : r.rlim_max};
  if (::setrlimit(resource, &raised) == 0) return;
  const int err = errno;
  rlimit capped{r.rlim_max, r.rlim_max};
  const bool partly = r.rlim_cur != r.rlim_max && ::setrlimit(resource, &capped) == 0;
  log_warning("%s: cannot raise %s for the unprivileged user (%s)%s; it may not get what %s asks for", key, name,
              std::strerror(err), partly ? ", raised the soft limit to the hard one" : "", key);
}

void file_hand_over(const PrivilegePlan& plan, const std::string& path, const char* key, bool own_group = false) {
  // The owner, and with own_group the group too: the socket without a
  // socket.group is "the daemon's own group", which is the user's, not root's.
  if (::lchown(path.c_str(), plan.uid, own_group ? plan.gid : static_cast<gid_t>(-1)) != 0)
    log_warning("%s: cannot give %s to user '%s' (%s); it may be left behind at exit", key, path.c_str(),
                plan.user.c_str(), std::strerror(errno));
}

}  // namespace

PrivilegePlan privileges_plan(const config::DaemonConfig& config, bool allow_root) {
  PrivilegePlan plan;
  if (::geteuid() != 0) return plan;
  if (allow_root) {
    plan.kind = PrivilegePlan::Kind::StayRoot;
    return plan;
  }
  const std::string& name = config.daemon.user;
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* found = nullptr;
  const int e = ::getpwnam_r(name.c_str(), &pw, buf.data(), buf.size(), &found);
  if (e != 0 || !found)
    throw config::ConfigError("running as root: no user '" + name +
                              "' to drop to; create it (the package does), set daemon.user, or pass --allow-root" +
                              (e != 0 ? std::string(" (user database: ") + std::strerror(e) + ")" : ""));
  if (found->pw_uid == 0)
    throw config::ConfigError("running as root: daemon.user = '" + name +
                              "' is root itself; name an unprivileged user, or pass --allow-root");
  plan.kind = PrivilegePlan::Kind::Drop;
  plan.user = name;
  plan.uid = found->pw_uid;
  plan.gid = found->pw_gid;
  return plan;
}

void privileges_prepare(const PrivilegePlan& plan, const config::DaemonConfig& config) {
  if (plan.kind != PrivilegePlan::Kind::Drop) return;
  const std::vector<gid_t> groups = groups_of(plan);
  // A socket systemd passed is not ours to make (sd_listen_fds(0) only looks).
  if (sd_listen_fds(0) <= 0) directory_prepare(plan, groups, directory_of(config.socket.path), "socket.path");
  if (config.mirror.enabled) {
    directory_prepare(plan, groups, directory_of(config.mirror.path), "mirror.path");
    // A mirror left by a daemon that ran as root: the user could not write
    // into it. Checked only: it is made (by the user) after it is claimed.
    struct stat st{};
    if (::stat(config.mirror.path.c_str(), &st) == 0 && S_ISDIR(st.st_mode) && !writable_for(st, plan, groups))
      fail_not_writable("mirror.path", config.mirror.path, plan);
  }
}

void privileges_drop(const PrivilegePlan& plan, const config::DaemonConfig& config, bool socket_activated) {
  if (plan.kind == PrivilegePlan::Kind::NotRoot) return;
  if (plan.kind == PrivilegePlan::Kind::StayRoot) {
    log_warning("running as root (--allow-root): not dropping privileges; every client talks to a root process");
    return;
  }
  // Made as root, removed by the user at exit: in a sticky directory (/tmp)
  // only their owner may remove them.
  if (!socket_activated) {
    file_hand_over(plan, config.socket.path, "socket.path", config.socket.group.empty());
    file_hand_over(plan, PathLock::lock_path_for(config.socket.path), "socket.path");
  }
  if (config.mirror.enabled) file_hand_over(plan, PathLock::lock_path_for(config.mirror.path), "mirror.path");

  // Before the drop: only root may raise them.
  if (config.realtime.priority > 0)
    rlimit_raise(RLIMIT_RTPRIO, static_cast<rlim_t>(config.realtime.priority), "RLIMIT_RTPRIO", "realtime.priority");
  if (config.realtime.lock_memory)
    rlimit_raise(RLIMIT_MEMLOCK, RLIM_INFINITY, "RLIMIT_MEMLOCK", "realtime.lock_memory");

  // Groups first: once the uid is gone, so is the right to change them. The
  // set*res* calls set the saved ids too, so nothing is left to switch back
  // to; glibc applies them to every thread (the i2cdev workers exist by now).
  const std::string who = "daemon.user = '" + plan.user + "'";
  if (::initgroups(plan.user.c_str(), plan.gid) != 0)
    throw std::runtime_error(who + ": initgroups: " + errno_text());
  if (::setresgid(plan.gid, plan.gid, plan.gid) != 0) throw std::runtime_error(who + ": setresgid: " + errno_text());
  if (::setresuid(plan.uid, plan.uid, plan.uid) != 0) throw std::runtime_error(who + ": setresuid: " + errno_text());

  uid_t ru = 0, eu = 0, su = 0;
  gid_t rg = 0, eg = 0, sg = 0;
  if (::getresuid(&ru, &eu, &su) != 0 || ::getresgid(&rg, &eg, &sg) != 0 || ru != plan.uid || eu != plan.uid ||
      su != plan.uid || rg != plan.gid || eg != plan.gid || sg != plan.gid)
    throw std::runtime_error(who + ": the process ids are not the user's after the drop");
  if (::setuid(0) == 0 || ::seteuid(0) == 0)
    throw std::runtime_error(who + ": root could be regained after the drop; refusing to run");
  log_info("running as user '%s' (uid %u, gid %u) from here on: devices open, socket bound", plan.user.c_str(),
           static_cast<unsigned>(plan.uid), static_cast<unsigned>(plan.gid));
}

}  // namespace imufuse::daemon
