#include "atomic_output.hpp"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "stream_output.hpp"

namespace imufuse::tools {
namespace {

// ---- the temporary files a signal must remove -------------------------------
// A fixed table, because the handler may only touch memory that is never
// reallocated, and may only call async-signal-safe functions (unlink,
// signal, raise). A slot's path is written before `used` is set and `used`
// is cleared before the path is reused, so the handler never reads a path
// that is being written. The largest writer, allan, has four outputs.
constexpr int kSlots = 8;
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};

struct Slot {
  volatile std::sig_atomic_t used = 0;
  char path[PATH_MAX] = {};
};
Slot g_slots[kSlots];

void on_stop_signal(int sig) {
  for (Slot& s : g_slots)
    if (s.used) ::unlink(s.path);
  // Die of the signal as if it had never been caught: the caller's shell
  // sees 128 + sig. The signal is blocked while its handler runs, so the
  // raise() takes effect on return.
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

// Installs the handler for each stop signal still at its default action.
void catch_stop_signals_for_cleanup() {
  for (int sig : kStopSignals) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    for (int other : kStopSignals) sigaddset(&sa.sa_mask, other);  // one clean-up at a time
    ::sigaction(sig, &sa, nullptr);
  }
}

int register_temp(const std::string& path) {
  if (path.size() >= PATH_MAX) return -1;
  for (int i = 0; i < kSlots; ++i) {
    Slot& s = g_slots[i];
    if (s.used) continue;
    std::memcpy(s.path, path.c_str(), path.size() + 1);
    std::atomic_signal_fence(std::memory_order_seq_cst);
    s.used = 1;
    return i;
  }
  return -1;
}

void unregister_temp(int slot) {
  if (slot >= 0) g_slots[slot].used = 0;
}

// Holds the stop signals off for its lifetime.
class SignalsHeld {
 public:
  SignalsHeld() {
    sigset_t set;
    sigemptyset(&set);
    for (int sig : kStopSignals) sigaddset(&set, sig);
    ::sigprocmask(SIG_BLOCK, &set, &old_);
  }
  ~SignalsHeld() { ::sigprocmask(SIG_SETMASK, &old_, nullptr); }
  SignalsHeld(const SignalsHeld&) = delete;
  SignalsHeld& operator=(const SignalsHeld&) = delete;

 private:
  sigset_t old_;
};

// Mode of a new file as open(2) would have made it: 0666 less the umask.
// umask() can only be read by setting it; the tools are single-threaded.
mode_t new_file_mode() {
  const mode_t mask = ::umask(022);
  ::umask(mask);
  return 0666 & ~mask;
}

void sync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  // Best effort: the rename is done; this only makes it durable sooner.
  if (::fsync(fd) != 0) {
  }
  ::close(fd);
}

std::string directory_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

AtomicOutput::~AtomicOutput() {
  if (!committed_) discard();
}

bool AtomicOutput::note(const char* what, int err) {
  if (error_.empty()) error_ = std::string(what) + " " + target_ + ": " + std::strerror(err);
  return false;
}

void AtomicOutput::discard() {
  open_ = false;
  if (fd_ >= 0) ::close(fd_), fd_ = -1;
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    unregister_temp(slot_), slot_ = -1;
    temp_.clear();
  }
}

bool AtomicOutput::open(const std::string& path) {
  discard();
  target_ = path;
  rename_to_.clear();
  error_.clear();
  prepared_ = committed_ = false;
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  // Through a symbolic link, as a plain open() would write: the rename
  // replaces the file it points to, not the link.
  std::string target = path;
  if (struct stat lst {}; exists && ::lstat(path.c_str(), &lst) == 0 && S_ISLNK(lst.st_mode))
    if (char* real = ::realpath(path.c_str(), nullptr)) target = real, std::free(real);
  if (exists && S_ISDIR(st.st_mode)) return note("cannot create", EISDIR);
  if (exists && !S_ISREG(st.st_mode)) {
    fd_ = ::open(target.c_str(), O_WRONLY | O_CLOEXEC);
    open_ = fd_ >= 0;
    return open_ || note("cannot open", errno);
  }
  // Name: the target's with a suffix, its base cut so that the temporary
  // name stays within NAME_MAX.
  rename_to_ = target;
  const std::string dir = directory_of(target);
  const auto slash = target.rfind('/');
  std::string base = slash == std::string::npos ? target : target.substr(slash + 1);
  if (base.size() > 200) base.resize(200);
  std::string temp = (slash == std::string::npos ? "" : dir + "/") + base + ".tmp-XXXXXX";
  catch_stop_signals_for_cleanup();
  {
    // mkstemp and the registration as one step, as far as signals go.
    SignalsHeld held;
    fd_ = ::mkostemp(temp.data(), O_CLOEXEC);
    if (fd_ < 0) return note("cannot create", errno);
    slot_ = register_temp(temp);
    temp_ = temp;
  }
  if (slot_ < 0) {
    discard();
    return note("cannot create", temp.size() >= PATH_MAX ? ENAMETOOLONG : EMFILE);
  }
  // mkstemp makes 0600; the output gets the mode a plain open() would give
  // it, or keeps the mode of the file it replaces.
  if (::fchmod(fd_, exists ? (st.st_mode & 07777) : new_file_mode()) != 0) {
    const int e = errno;
    discard();
    return note("cannot create", e);
  }
  open_ = true;
  return true;
}

bool AtomicOutput::write(std::string_view bytes) {
  if (fd_ < 0) return note("write error on", EBADF);
  return write_all(fd_, bytes) || note("write error on", errno);
}

bool AtomicOutput::prepare() {
  if (prepared_) return true;
  if (fd_ < 0) return note("write error on", EBADF);
  // A device or a FIFO may not support fsync (EINVAL): nothing to make durable.
  if (!temp_.empty() && ::fsync(fd_) != 0) return note("write error on", errno);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) return note("write error on", errno);
  prepared_ = true;
  return true;
}

bool AtomicOutput::commit() {
  if (committed_) return true;
  if (!prepare()) return false;
  if (!temp_.empty()) {
    if (::rename(temp_.c_str(), rename_to_.c_str()) != 0) return note("cannot create", errno);
    unregister_temp(slot_), slot_ = -1;
    temp_.clear();
    sync_directory(directory_of(rename_to_));
  }
  committed_ = true;
  open_ = false;
  return true;
}

void AtomicOutput::remove_committed() {
  if (committed_ && !rename_to_.empty()) ::unlink(rename_to_.c_str());
}

bool commit_all(std::initializer_list<AtomicOutput*> outputs, std::string* err) {
  for (AtomicOutput* o : outputs)
    if (o->is_open() && !o->prepare()) return *err = o->error(), false;
  SignalsHeld held;
  std::vector<AtomicOutput*> done;
  for (AtomicOutput* o : outputs) {
    if (!o->is_open()) continue;
    if (!o->commit()) {
      // All or none: the ones already renamed go too.
      for (AtomicOutput* d : done) d->remove_committed();
      *err = o->error();
      return false;
    }
    done.push_back(o);
  }
  return true;
}

}  // namespace imufuse::tools
