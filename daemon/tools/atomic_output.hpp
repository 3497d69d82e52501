// An output file that appears whole or not at all. Every command that writes
// a file writes it through this: the bytes go to a temporary file next to
// the target ("NAME.tmp-XXXXXX", same directory so that rename() is atomic),
// and commit() fsyncs it and renames it onto the target. An output that is
// not committed (an error, an exception, a return) is removed by the
// destructor, and one cut short by SIGINT, SIGTERM or SIGHUP is removed by
// the signal handler, which then lets the signal kill the process as it
// would have. Only kill -9 or a crash can leave a temporary file behind,
// and never a partial target.
//
// A target that exists and is not a regular file (/dev/null, a FIFO, a
// terminal) cannot be replaced by a rename, and must not be: it is written
// in place, with no temporary file.
//
// The signal handler is installed only where SIGINT, SIGTERM or SIGHUP still
// has its default action: a command that handles them itself (record ends
// the recording on Ctrl-C and commits what it has) keeps its own handler.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <string>
#include <string_view>

namespace imufuse::tools {

class AtomicOutput {
 public:
  AtomicOutput() = default;
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  // Creates the temporary file for `target`. False with error() set when
  // the directory is missing or not writable, or the target is a directory.
  bool open(const std::string& target);
  // Appends all of `bytes`; false with error() set (a full disk).
  bool write(std::string_view bytes);
  // Flushes the data to disk and closes the file: after this only the
  // rename is left, which fails only if the directory changes under us.
  bool prepare();
  // prepare() if not done, then the rename onto the target.
  bool commit();

  // After a commit, removes what it renamed into place (never a file written
  // in place): for commit_all, when a later output of the set fails.
  void remove_committed();

  // open() succeeded, and the output is neither committed nor discarded.
  bool is_open() const { return open_; }
  const std::string& target() const { return target_; }
  // "cannot create PATH: reason", "write error on PATH: reason", ...
  const std::string& error() const { return error_; }

 private:
  bool note(const char* what, int err);
  void discard();

  std::string target_;     // as given, for messages
  std::string rename_to_;  // the file it names, symbolic links followed; empty when in place
  std::string temp_;  // empty when writing in place or when nothing is open
  int fd_ = -1;
  int slot_ = -1;     // in the signal handler's table of temporary files
  bool open_ = false;
  bool prepared_ = false;
  bool committed_ = false;
  std::string error_;
};

// Commits several outputs as one: all are prepared first, so any failure to
// write one leaves none of them; the renames then run with the stop signals
// held off, so an interrupt lands before the first or after the last, and a
// rename that fails takes back the ones before it. Outputs that are not
// open are skipped. False with *err set to the first failure; outputs not
// committed are removed when they are destroyed.
bool commit_all(std::initializer_list<AtomicOutput*> outputs, std::string* err);

}  // namespace imufuse::tools
