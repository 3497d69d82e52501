// What a reader of the IIO mirror sees while the daemon rewrites it (SPEC §4:
// a reader never sees a torn value). The mirror replaces a file (a new one,
// then a rename over the old) and never writes to a file that has its public
// name, so an open file never changes under its reader, and every read is
// one whole value, however many updates run while readers read.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using imufuse::test::TestClient;
using json = nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

// The daemon with its mirror updated at `mirror_hz`.
std::unique_ptr<DaemonProcess> start(const TempDir& d, double mirror_hz) {
  const std::string conf = d.path("imufused.conf");
  imufuse::test::write_file(conf, "[mirror]\nrate = " + std::to_string(mirror_hz) + "\n");
  return std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::vector<std::string>{"--simulate", "--config", conf},
                                         d.dir().string());
}

bool eventually(const std::function<bool()>& ok) {
  for (int i = 0; i < 300; ++i) {
    if (ok()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return ok();
}

// All of what an open file holds from offset 0, as cat would read it.
std::string read_from_start(int fd) {
  std::string text;
  char buf[256];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n <= 0) return text;
    text.append(buf, static_cast<std::size_t>(n));
    at += n;
  }
}

// The file's text, or what went wrong in parentheses (never a value).
std::string slurp(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "(cannot open: " + std::string(std::strerror(errno)) + ")";
  std::string text = read_from_start(fd);
  ::close(fd);
  return text;
}

}  // namespace

TEST(MirrorReaders, AnOpenFileNeverChangesUnderItsReader) {
  TempDir d;
  auto p = start(d, 50);
  const std::string m = p->mirror_path();
  const std::vector<std::string> files = {m + "/iio:device0/in_accel_z_raw", m + "/iio:device0/in_anglvel_x_raw",
                                          m + "/iio:device0/in_temp_raw", m + "/iio:device1/in_accel_x_raw",
                                          m + "/iio:device2/in_anglvel_y_raw", m + "/iio:device3/health_counters"};
  ASSERT_TRUE(eventually([&] {
    for (const std::string& f : files)
      if (!fs::exists(f)) return false;
    return true;
  })) << p->log();
  struct Held {
    int fd;
    std::string text;
    struct stat st;
  };
  std::vector<Held> held;
  for (const std::string& f : files) {
    Held h{::open(f.c_str(), O_RDONLY | O_CLOEXEC), "", {}};
    ASSERT_GE(h.fd, 0) << f;
    h.text = read_from_start(h.fd);
    ASSERT_EQ(::fstat(h.fd, &h.st), 0);
    held.push_back(h);
  }
  std::this_thread::sleep_for(400ms);  // some 20 updates of the mirror
  for (std::size_t i = 0; i < files.size(); ++i) {
    struct stat now{};
    ASSERT_EQ(::fstat(held[i].fd, &now), 0);
    EXPECT_EQ(read_from_start(held[i].fd), held[i].text) << files[i] << ": changed under its reader";
    EXPECT_EQ(now.st_mtim.tv_nsec, held[i].st.st_mtim.tv_nsec) << files[i];
    EXPECT_EQ(now.st_size, held[i].st.st_size) << files[i];
    ::close(held[i].fd);
  }
  // The fused accel z has 1e-5 m/s^2 steps: it has changed, by a new file
  // under the name, while the reader's file stayed as it was.
  struct stat named{};
  ASSERT_EQ(::stat(files[0].c_str(), &named), 0);
  EXPECT_NE(named.st_ino, held[0].st.st_ino) << "the value was written into the file its reader holds";
  EXPECT_NE(slurp(files[0]), held[0].text);
}

TEST(MirrorReaders, EveryReadIsOneWholeValueWhileTheValuesChange) {
  TempDir d;
  auto p = start(d, 200);  // as many replacements as the daemon makes
  const std::string m = p->mirror_path();
  const std::vector<std::string> raw = {m + "/iio:device0/in_accel_z_raw", m + "/iio:device0/in_anglvel_z_raw",
                                        m + "/iio:device1/in_accel_x_raw", m + "/iio:device4/in_temp_raw"};
  const std::string counters = m + "/iio:device2/health_counters";
  const std::regex one_value("-?[0-9]+\n");
  const std::regex counter_lines("([a-z_]+ [0-9]+\n){9}");
  ASSERT_TRUE(eventually([&] {
    for (const std::string& f : raw)
      if (!std::regex_match(slurp(f), one_value)) return false;
    return std::regex_match(slurp(counters), counter_lines);
  })) << p->log();
  std::atomic<bool> stop{false};
  std::atomic<int> reads{0}, torn{0};
  std::vector<std::set<std::string>> seen(raw.size() + 1);
  std::vector<std::string> first_torn(raw.size() + 1);
  std::vector<std::thread> readers;
  for (std::size_t i = 0; i <= raw.size(); ++i)
    readers.emplace_back([&, i] {
      const bool is_counters = i == raw.size();
      const std::string& f = is_counters ? counters : raw[i];
      while (!stop.load()) {
        const std::string text = slurp(f);
        ++reads;
        if (!std::regex_match(text, is_counters ? counter_lines : one_value)) {
          if (torn++ == 0) first_torn[i] = f + ": '" + text + "'";
        } else if (seen[i].size() < 1000) {
          seen[i].insert(text);
        }
      }
    });
  std::this_thread::sleep_for(1500ms);
  stop = true;
  for (auto& t : readers) t.join();
  std::string which;
  for (const std::string& s : first_torn) which += s;
  EXPECT_EQ(torn.load(), 0) << "of " << reads.load() << " reads; the first: " << which << "\n" << p->log();
  EXPECT_GT(reads.load(), 1000);
  // The reads ran across updates: the fused values changed under them. (Not
  // many on a disk filesystem, where each rename over a file costs a flush
  // and five readers compete for the CPUs.)
  EXPECT_GE(seen[0].size(), 3u);
  EXPECT_GE(seen[1].size(), 3u);
}

TEST(MirrorReaders, ABandwidthFileReplacedByARenameIsApplied) {
  // Editors and `install` replace a file rather than write into it: the
  // mirror sees that too, not only open-write-close.
  TempDir d;
  auto p = start(d, 10);
  const std::string dev0 = p->mirror_path() + "/iio:device0";
  const std::string f = dev0 + "/in_anglvel_filter_low_pass_3db_frequency";
  ASSERT_TRUE(eventually([&] { return slurp(f) == "10.000000\n"; })) << p->log();
  { std::ofstream(dev0 + "/new-bandwidth") << "4.5\n"; }
  ASSERT_EQ(::rename((dev0 + "/new-bandwidth").c_str(), f.c_str()), 0);
  auto status_bw = [&] {
    TestClient c(p->socket_path());
    c.send("{\"cmd\":\"status\"}\n");
    return json::parse(*c.line_of("STATUS"))["gyro_bandwidth"].get<double>();
  };
  EXPECT_TRUE(eventually([&] { return status_bw() == 4.5; })) << p->log();
  EXPECT_TRUE(eventually([&] { return slurp(f) == "4.500000\n"; })) << p->log();
}

TEST(MirrorReaders, AWriteIsStillHandledWhenTheSamplesStop) {
  // The mirror's upkeep rides on the samples' wake-ups; with none (a bus
  // that hangs) its timer takes over, and a write is still checked.
  TempDir d;
  const std::string conf = d.path("imufused.conf");
  imufuse::test::write_file(conf, "[acquisition.sim]\nstall_after = 0.5\n");
  DaemonProcess p(IMUFUSED_BIN, {"--simulate", "--config", conf}, d.dir().string());
  const std::string f = p.mirror_path() + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency";
  ASSERT_TRUE(eventually([&] { return slurp(f) == "10.000000\n"; })) << p.log();
  std::this_thread::sleep_for(1500ms);  // stalled since 0.5 s
  TestClient c(p.socket_path());
  c.send("{\"cmd\":\"status\"}\n");
  const auto samples = json::parse(*c.line_of("STATUS"))["samples"].get<std::uint64_t>();
  std::this_thread::sleep_for(200ms);
  c.send("{\"cmd\":\"status\"}\n");
  ASSERT_EQ(json::parse(*c.line_of("STATUS"))["samples"].get<std::uint64_t>(), samples) << "not stalled";
  { std::ofstream(f) << "fast\n"; }
  EXPECT_TRUE(eventually([&] { return p.log().find("rejected 'fast'") != std::string::npos; })) << p.log();
  EXPECT_TRUE(eventually([&] { return slurp(f) == "10.000000\n"; }));
}
