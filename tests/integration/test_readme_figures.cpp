// The README's figures are what the commands print (issue 13). A block in the
// README that follows a marker line
//     <!-- readme-check: imufuse ARGS -->
// is a fenced excerpt of what `imufuse ARGS` prints: every line of it must be
// a line of the command's output (runs of blanks count as one), so that a
// change in the code that moves a figure fails here until the README follows.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string squeeze(const std::string& line) {
  std::string out;
  std::istringstream in(line);
  for (std::string w; in >> w;) {
    if (!out.empty()) out += ' ';
    out += w;
  }
  return out;
}

struct Check {
  std::string args;
  std::vector<std::string> lines;
};

std::vector<Check> checks_in(const std::string& path) {
  std::ifstream in(path);
  std::vector<Check> out;
  const std::string marker = "<!-- readme-check: imufuse ";
  enum { Outside, Fence, Inside } where = Outside;
  for (std::string line; std::getline(in, line);) {
    if (where == Outside && line.rfind(marker, 0) == 0) {
      const std::size_t end = line.find(" -->");
      out.push_back({line.substr(marker.size(), end - marker.size()), {}});
      where = Fence;
    } else if (where == Fence && line.rfind("```", 0) == 0) {
      where = Inside;
    } else if (where == Inside) {
      if (line.rfind("```", 0) == 0) where = Outside;
      else if (!squeeze(line).empty()) out.back().lines.push_back(squeeze(line));
    }
  }
  return out;
}

}  // namespace

TEST(ReadmeFigures, ReproduceLinesAreWhatReproducePrints) {
  const std::vector<Check> checks = checks_in(IMUFUSE_README);
  ASSERT_FALSE(checks.empty()) << "no readme-check block in " << IMUFUSE_README;
  for (const Check& c : checks) {
    ASSERT_FALSE(c.lines.empty()) << c.args;
    FILE* p = popen((std::string(IMUFUSE_BIN) + " " + c.args + " 2>/dev/null").c_str(), "r");
    ASSERT_TRUE(p);
    std::string text;
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    const int st = pclose(p);
    ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << c.args;
    std::set<std::string> printed;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) printed.insert(squeeze(line));
    for (const std::string& want : c.lines)
      EXPECT_TRUE(printed.count(want)) << "README.md says `imufuse " << c.args << "` prints\n  " << want
                                       << "\nbut it printed:\n"
                                       << text;
  }
}
