// Running `imufuse probe` from a test: its exit status and what it printed.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace imufuse::test {

struct Ran {
  int status = -1;
  std::string out, err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A file the test writes under ::testing::TempDir(), named per process (ctest
// runs these tests in parallel processes). Removed when the test ends, unless
// it failed: then it is kept, and its path printed, to be looked at.
class ScratchFile {
 public:
  ScratchFile(const std::string& stem, const std::string& extension)
      : path_(::testing::TempDir() + stem + "_" + std::to_string(getpid()) + extension) {}
  ~ScratchFile() {
    if (::testing::Test::HasFailure()) {
      std::printf("kept %s\n", path_.c_str());
    } else {
      std::remove(path_.c_str());
    }
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline Ran run(const std::string& cmd) {
  // Only the capture: what it held is in the result, so it goes either way.
  const std::string stem = ::testing::TempDir() + "probe_" + std::to_string(getpid());
  const std::string out = stem + ".out", err = stem + ".err";
  const int rc = std::system((cmd + " >" + out + " 2>" + err).c_str());
  Ran r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::remove(out.c_str());
  std::remove(err.c_str());
  return r;
}

inline std::string probe(const std::string& args) { return std::string(IMUFUSE_BIN) + " probe " + args; }

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

}  // namespace imufuse::test
