// The imufuse client commands (stream, status, set, record, top) end to end:
// the real imufuse binary against the real imufused --simulate, each test on
// its own socket and mirror directory so that ctest -j can run them side by side.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <imufuse/protocol.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "csv.hpp"
#include "daemon_process.hpp"
#include "protocol_codec.hpp"
#include "temp_dir.hpp"

using imufuse::test::DaemonProcess;
using imufuse::test::TempDir;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

// The simulated array's fused gyro noise density: the paper's Table 1 ARW of
// the four sensors combined by inverse variance, per axis (rad/s/sqrt(Hz)).
constexpr double kFusedGyroNoiseDensity = 8.97e-5;

struct Result {
  int status = -1;  // exit status, or -signal
  std::string out, err;
};

// A started imufuse (or setpriv ... imufuse) with stdout and stderr in files,
// or stdout on a pipe the test reads.
class Child {
 public:
  Child(const TempDir& d, std::vector<std::string> argv, bool stdout_pipe = false) {
    static std::atomic<int> counter{0};
    const std::string tag = std::to_string(counter++);
    out_path_ = d.path("out-" + tag);
    err_path_ = d.path("err-" + tag);
    int fds[2] = {-1, -1};
    if (stdout_pipe && ::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const int in = ::open("/dev/null", O_RDONLY);
      const int out = stdout_pipe ? fds[1] : ::open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = ::open(err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(in, 0);
      ::dup2(out, 1);
      ::dup2(err, 2);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      _exit(127);
    }
    if (stdout_pipe) {
      ::close(fds[1]);
      pipe_ = fds[0];
    }
  }
  ~Child() {
    if (pipe_ >= 0) ::close(pipe_);
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  int pipe() const { return pipe_; }
  void close_pipe() {
    ::close(pipe_);
    pipe_ = -1;
  }
  // Waits for the exit (killing the child after `timeout`).
  Result finish(std::chrono::milliseconds timeout = 30s) {
    Result r;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) != pid_) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(5ms);
    }
    reaped_ = true;
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    r.out = imufuse::test::read_file(out_path_);
    r.err = imufuse::test::read_file(err_path_);
    return r;
  }

 private:
  pid_t pid_ = -1;
  int pipe_ = -1;
  bool reaped_ = false;
  std::string out_path_, err_path_;
};

std::vector<std::string> imufuse_args(std::vector<std::string> args) {
  args.insert(args.begin(), IMUFUSE_BIN);
  return args;
}

Result run(const TempDir& d, std::vector<std::string> args, std::chrono::milliseconds timeout = 30s) {
  return Child(d, imufuse_args(std::move(args))).finish(timeout);
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::unique_ptr<DaemonProcess> start_daemon(const TempDir& d, std::vector<std::string> args = {"--simulate"}) {
  return std::make_unique<DaemonProcess>(IMUFUSED_BIN, std::move(args), d.dir().string());
}

std::string config_file(const TempDir& d, const std::string& toml) {
  const std::string path = d.path("imufused.conf");
  imufuse::test::write_file(path, toml);
  return path;
}

// A CSV file as the tools read it; fails the test when it does not load.
imufuse::codec::NumericTable load_csv(const std::string& path) {
  std::istringstream in(imufuse::test::read_file(path));
  imufuse::codec::NumericTable t;
  std::string err;
  EXPECT_TRUE(imufuse::codec::load_numeric_table(in, path, {}, t, &err)) << err;
  return t;
}

const std::vector<double>& column(const imufuse::codec::NumericTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.names.size(); ++i)
    if (t.names[i] == name) return t.columns[i];
  static const std::vector<double> none;
  ADD_FAILURE() << "no column " << name;
  return none;
}

double rate_of(const std::vector<double>& t) {
  return t.size() > 1 ? static_cast<double>(t.size() - 1) / (t.back() - t.front()) : 0;
}

const std::vector<std::string> kFusedColumns = {"t", "gyro_x", "gyro_y", "gyro_z", "accel_x",
                                                "accel_y", "accel_z", "used"};

}  // namespace

TEST(ClientCommands, StreamJsonPrintsTheDaemonsSamplesAtTheRate) {
  TempDir d;
  auto daemon = start_daemon(d);
  const Result r = run(d, {"stream", "--socket", daemon->socket_path(), "--count", "400"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 400u);
  std::vector<imufuse::codec::DecodedSample> s(lines.size());
  std::string err;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    ASSERT_TRUE(imufuse::codec::parse_sample_json(lines[i], s[i], err)) << err << ": " << lines[i];
    EXPECT_FALSE(s[i].raw);
    if (i) {
      EXPECT_EQ(s[i].fused.seq, s[i - 1].fused.seq + 1);
    }
  }
  const double secs = static_cast<double>(s.back().fused.t_ns - s.front().fused.t_ns) * 1e-9;
  EXPECT_NEAR(399 / secs, 200.0, 10.0);
  EXPECT_EQ(s.back().fused.used, 15u);
  EXPECT_EQ(s.back().fused.valid, IMUFUSE_CHANNELS_ALL);
  EXPECT_NEAR(s.back().fused.accel[2], 9.80665, 0.1);
  EXPECT_TRUE(std::isfinite(s.back().fused.temp));
}

TEST(ClientCommands, StreamCsvHasTheSpecColumnsAndTheRate) {
  TempDir d;
  auto daemon = start_daemon(d);
  const Result r = run(d, {"stream", "--socket", daemon->socket_path(), "--format", "csv", "--count", "400"});
  ASSERT_EQ(r.status, 0) << r.err;
  imufuse::test::write_file(d.path("s.csv"), r.out);
  const auto t = load_csv(d.path("s.csv"));
  EXPECT_EQ(t.names, kFusedColumns);
  const auto& tc = column(t, "t");
  ASSERT_EQ(tc.size(), 400u);
  EXPECT_NEAR(rate_of(tc), 200.0, 10.0);
  EXPECT_EQ(column(t, "used").back(), 15);
  EXPECT_NEAR(column(t, "accel_z").back(), 9.80665, 0.1);
  EXPECT_LT(std::abs(column(t, "gyro_x").back()), 0.01);  // static: noise only, in rad/s
}

TEST(ClientCommands, StreamRawAddsEachSensorsColumnsAndDecimateThinsTheStream) {
  TempDir d;
  auto daemon = start_daemon(d);
  const Result r = run(d, {"stream", "--socket", daemon->socket_path(), "--format", "csv", "--raw", "--decimate",
                           "4", "--count", "60"});
  ASSERT_EQ(r.status, 0) << r.err;
  imufuse::test::write_file(d.path("s.csv"), r.out);
  const auto t = load_csv(d.path("s.csv"));
  std::vector<std::string> want = kFusedColumns;
  for (int i = 0; i < 4; ++i) {
    for (const char* type : {"gyro", "accel"})
      for (const char* axis : {"x", "y", "z"}) want.push_back(type + std::to_string(i) + "_" + axis);
    want.push_back("temp" + std::to_string(i));
  }
  EXPECT_EQ(t.names, want);
  ASSERT_EQ(column(t, "t").size(), 60u);
  EXPECT_NEAR(rate_of(column(t, "t")), 50.0, 2.5);
  for (int i = 0; i < 4; ++i) {
    const std::string n = std::to_string(i);
    EXPECT_NEAR(column(t, "accel" + n + "_z").back(), 9.80665, 0.5);
    EXPECT_NEAR(column(t, "temp" + n).back(), 25, 5);
    EXPECT_LT(std::abs(column(t, "gyro" + n + "_y").back()), 0.05);
  }

  // The JSON stream carries the same per-sensor part.
  const Result j = run(d, {"stream", "--socket", daemon->socket_path(), "--raw", "--count", "1"});
  ASSERT_EQ(j.status, 0) << j.err;
  imufuse::codec::DecodedSample s;
  std::string err;
  ASSERT_TRUE(imufuse::codec::parse_sample_json(lines_of(j.out).at(0), s, err)) << err;
  ASSERT_TRUE(s.raw);
  EXPECT_EQ(s.raw->n_sensors, 4);
}

TEST(ClientCommands, StreamBinaryWritesFramesThePublicHeaderDecodes) {
  TempDir d;
  auto daemon = start_daemon(d);
  const Result r = run(d, {"stream", "--socket", daemon->socket_path(), "--format", "binary", "--count", "400"});
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.out.size(), 400u * IMUFUSE_IMU_FRAME_SIZE);
  std::vector<imufuse_imu_frame> frames(400);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const char* p = r.out.data() + i * IMUFUSE_IMU_FRAME_SIZE;
    ASSERT_EQ(imufuse_frame_check(p, IMUFUSE_IMU_FRAME_SIZE), IMUFUSE_FRAME_OK) << "frame " << i;
    std::memcpy(&frames[i], p, sizeof frames[i]);
    EXPECT_EQ(frames[i].header.type, IMUFUSE_FRAME_IMU);
    if (i) {
      EXPECT_EQ(frames[i].seq, frames[i - 1].seq + 1);
    }
  }
  const double secs = static_cast<double>(frames.back().t_ns - frames.front().t_ns) * 1e-9;
  EXPECT_NEAR(399 / secs, 200.0, 10.0);
  EXPECT_EQ(frames.back().used, 15u);
  EXPECT_NEAR(frames.back().accel[2], 9.80665, 0.1);

  // With --raw each IMU frame is followed by the RAW frame of the same sample.
  const Result raw =
      run(d, {"stream", "--socket", daemon->socket_path(), "--format", "binary", "--raw", "--count", "5"});
  ASSERT_EQ(raw.status, 0) << raw.err;
  ASSERT_EQ(raw.out.size(), 5 * (IMUFUSE_IMU_FRAME_SIZE + IMUFUSE_RAW_FRAME_SIZE(4)));
  for (std::size_t off = 0; off < raw.out.size(); off += IMUFUSE_IMU_FRAME_SIZE + IMUFUSE_RAW_FRAME_SIZE(4)) {
    const char* imu = raw.out.data() + off;
    const char* rf = imu + IMUFUSE_IMU_FRAME_SIZE;
    ASSERT_EQ(imufuse_frame_check(rf, IMUFUSE_RAW_FRAME_SIZE(4)), IMUFUSE_FRAME_OK);
    EXPECT_EQ(static_cast<std::uint8_t>(rf[5]), IMUFUSE_FRAME_RAW);
    EXPECT_EQ(imufuse_le64(rf + 8), imufuse_le64(imu + 8));  // same seq
    EXPECT_EQ(static_cast<std::uint8_t>(rf[24]), 4);
  }
}

TEST(ClientCommands, StatusIsReadableAndJsonIsTheDaemonsLine) {
  TempDir d;
  auto daemon = start_daemon(d);
  std::this_thread::sleep_for(1200ms);  // the daemon measures its rate over whole seconds
  const Result h = run(d, {"status", "--socket", daemon->socket_path()});
  ASSERT_EQ(h.status, 0) << h.err;
  for (const char* want : {"backend     sim", "rate        ", " Hz", "samples", "overruns", "jitter      p50 ",
                           "µs, p99 ", "latency     p50 ", "(since start", "  recent\n",
                           "    jitter    p50 ", " cycles in the last ", "    latency   p50 ", " samples in the last ",
                           "clients     1", "dropped     0", "bandwidth   gyro 10 Hz, accel 10 Hz",
                           "decimate    1", "sensors     4, 4 in use", "mpu9150", "nack 0"})
    EXPECT_NE(h.out.find(want), std::string::npos) << "no '" << want << "' in\n" << h.out;

  const Result j = run(d, {"status", "--json", "--socket", daemon->socket_path()});
  ASSERT_EQ(j.status, 0) << j.err;
  ASSERT_EQ(lines_of(j.out).size(), 1u);
  const json s = json::parse(j.out);
  EXPECT_EQ(s["class"], "STATUS");
  EXPECT_NEAR(s["rate"].get<double>(), 200.0, 10.0);
  EXPECT_EQ(s["backend"], "sim");
  EXPECT_EQ(s["sensors"].size(), 4u);
  // Younger than 8 s, the least the recent window holds: it covers the
  // daemon's life, and every cycle so far is in it. Cycles not yet published
  // (at most the 512 of the hand-off queue) are not in `samples`.
  const json& rj = s["recent"]["jitter_ns"];
  ASSERT_LT(s["uptime_s"].get<double>(), 8.0) << "the test itself took too long to get here";
  EXPECT_NEAR(rj["seconds"].get<double>(), s["uptime_s"].get<double>(), 0.5);
  const auto recent_cycles = rj["count"].get<std::uint64_t>();
  EXPECT_GE(recent_cycles, 200u);
  EXPECT_LE(recent_cycles, s["samples"].get<std::uint64_t>() + 512 + 50);
}

// A protocol-1.0 daemon, which predates latency_ns: one connection, the
// VERSION line, then a 1.0 STATUS for whatever the client sends.
class Protocol10Daemon {
 public:
  explicit Protocol10Daemon(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path.c_str());
    listening_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::listen(fd_, 4) == 0;
    if (!listening_) error_ = std::strerror(errno);
    thread_ = std::thread([this] { serve(); });
  }
  bool listening() const { return listening_; }
  const std::string& error() const { return error_; }
  ~Protocol10Daemon() {
    ::shutdown(fd_, SHUT_RDWR);
    thread_.join();
    ::close(fd_);
    ::unlink(path_.c_str());
  }

 private:
  void serve() {
    const int c = ::accept(fd_, nullptr, nullptr);
    if (c < 0) return;
    send_line(c, R"({"class":"VERSION","proto_major":1,"proto_minor":0,"release":"0.0.9","rate":200.0,"sensors":1})");
    char buf[512];
    if (::read(c, buf, sizeof buf) > 0)
      send_line(c, R"({"class":"STATUS","rate":200.0,"samples":1000,"overruns":0,)"
                   R"("jitter_ns":{"p50":1200,"p99":45000,"max":250000},"clients":1,"dropped":0,)"
                   R"("uptime_s":5.0,"gyro_bandwidth":10.0,"accel_bandwidth":10.0,"decimate":1,"backend":"sim",)"
                   R"("sensors":[{"index":0,"model":"mpu9150","in_use":true,"counters":{"nack":0}}]})");
    ::close(c);
  }
  static void send_line(int fd, std::string line) {
    line += '\n';
    EXPECT_EQ(::write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  }
  std::string path_;
  int fd_ = -1;
  bool listening_ = false;
  std::string error_;
  std::thread thread_;
};

TEST(ClientCommands, StatusSaysNotMeasuredForALatencyAProtocol10DaemonLacks) {
  TempDir d;
  const std::string sock = d.path("old.sock");
  Protocol10Daemon old(sock);
  ASSERT_TRUE(old.listening()) << sock << ": " << old.error();
  const Result h = run(d, {"status", "--socket", sock});
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_NE(h.out.find("latency     n/a"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("recent      n/a"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("jitter      p50 1.2 µs, p99 45.0 µs"), std::string::npos) << h.out;
}

TEST(ClientCommands, SetChangesTheFilterAndStatusShowsIt) {
  TempDir d;
  auto daemon = start_daemon(d);
  const std::string& sock = daemon->socket_path();
  const Result r = run(d, {"set", "gyro-bandwidth", "5", "--socket", sock});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "gyro bandwidth 5 Hz, accel bandwidth 10 Hz, decimate 1\n");
  const Result r2 = run(d, {"set", "accel-bandwidth", "7.5", "decimate", "2", "--socket", sock});
  ASSERT_EQ(r2.status, 0) << r2.err;
  EXPECT_EQ(r2.out, "gyro bandwidth 5 Hz, accel bandwidth 7.5 Hz, decimate 2\n");

  const Result h = run(d, {"status", "--socket", sock});
  EXPECT_NE(h.out.find("bandwidth   gyro 5 Hz, accel 7.5 Hz"), std::string::npos) << h.out;
  const json s = json::parse(run(d, {"status", "--json", "--socket", sock}).out);
  EXPECT_EQ(s["gyro_bandwidth"], 5.0);
  EXPECT_EQ(s["decimate"], 2);

  // Values the client or the daemon refuse: 64, one line, nothing changed.
  for (const std::vector<std::string>& bad : std::vector<std::vector<std::string>>{
           {"gyro-bandwidth", "500"}, {"gyro-bandwidth", "-1"}, {"decimate", "0"}, {"decimate", "2.5"},
           {"roll-rate", "3"}, {"gyro-bandwidth"}}) {
    std::vector<std::string> args{"set"};
    args.insert(args.end(), bad.begin(), bad.end());
    args.insert(args.end(), {"--socket", sock});
    const Result e = run(d, args);
    EXPECT_EQ(e.status, 64) << bad[0];
    EXPECT_EQ(lines_of(e.err).size(), 1u) << e.err;
  }
  EXPECT_EQ(json::parse(run(d, {"status", "--json", "--socket", sock}).out)["gyro_bandwidth"], 5.0);
}

// One rule (fusion::bandwidth_error) for every way in: a bandwidth so small
// that the gain underflows would freeze the output, and is refused alike.
TEST(ClientCommands, OneBandwidthRuleForSetTheMirrorTheConfigAndFuse) {
  TempDir d;
  auto daemon = start_daemon(d);
  const std::string sock = daemon->socket_path();
  const std::string rule = "must be at least 1e-6 Hz";
  const Result set = run(d, {"set", "gyro-bandwidth", "1e-300", "--socket", sock});
  EXPECT_EQ(set.status, 64);
  EXPECT_NE(set.err.find("gyro_bandwidth: " + rule), std::string::npos) << set.err;
  const Result high = run(d, {"set", "accel-bandwidth", "100", "--socket", sock});
  EXPECT_NE(high.err.find("accel_bandwidth: must be below half the sample rate"), std::string::npos) << high.err;

  const std::string f = daemon->mirror_path() + "/iio:device0/in_anglvel_filter_low_pass_3db_frequency";
  imufuse::test::write_file(f, "1e-300\n");
  bool reverted = false;
  for (int i = 0; i < 300 && !reverted; ++i) {
    std::this_thread::sleep_for(10ms);
    reverted = daemon->log().find("rejected '1e-300': " + rule) != std::string::npos;
  }
  EXPECT_TRUE(reverted) << daemon->log();
  EXPECT_EQ(json::parse(run(d, {"status", "--json", "--socket", sock}).out)["gyro_bandwidth"], 10.0);

  const std::string conf = config_file(d, "[fusion]\ngyro_bandwidth = 1e-300\n");
  DaemonProcess check(IMUFUSED_BIN, {"--config", conf, "--check-config"}, d.dir().string(), {}, false, false);
  EXPECT_EQ(check.wait(10s), 78);
  EXPECT_NE(check.log().find("fusion.gyro_bandwidth: " + rule), std::string::npos) << check.log();

  ASSERT_EQ(run(d, {"simulate", "-o", d.path("raw.csv"), "--seconds", "1"}).status, 0);
  const Result fuse = run(d, {"fuse", "-i", d.path("raw.csv"), "-o", d.path("f.csv"), "--rate", "200",
                              "--gyro-bandwidth", "1e-300"});
  EXPECT_EQ(fuse.status, 64) << fuse.err;
  EXPECT_NE(fuse.err.find("--gyro-bandwidth " + rule), std::string::npos) << fuse.err;
}

TEST(ClientCommands, SetFromAnUnprivilegedUidIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run the client under another uid";
  if (::access("/usr/bin/setpriv", X_OK) != 0) GTEST_SKIP() << "no setpriv";
  TempDir d;
  // The other uid must reach the socket: the directory and the socket open to all.
  std::filesystem::permissions(d.dir(), std::filesystem::perms(0755));
  const std::string conf = config_file(d, "[socket]\nmode = 0o666\n");
  auto daemon = start_daemon(d, {"--simulate", "--config", conf});
  const std::string& sock = daemon->socket_path();

  std::vector<std::string> args{"setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", IMUFUSE_BIN,
                                "set",     "gyro-bandwidth", "5",            "--socket",       sock};
  const Result r = Child(d, args).finish(10s);
  EXPECT_EQ(r.status, 77) << r.err;
  ASSERT_EQ(lines_of(r.err).size(), 1u) << r.err;
  // Refused by the daemon (SO_PEERCRED), not by the file system.
  EXPECT_EQ(r.err.rfind("imufuse set: imufused refused: permission denied", 0), 0u) << r.err;

  // The same uid may still read.
  args[5] = "status";
  args.erase(args.begin() + 6, args.begin() + 8);
  const Result s = Child(d, args).finish(10s);
  EXPECT_EQ(s.status, 0) << s.err;
  EXPECT_NE(s.out.find("bandwidth   gyro 10 Hz"), std::string::npos) << s.out;
}

TEST(ClientCommands, RecordThenAllanRecoversTheFusedNoiseDensity) {
  TempDir d;
  // A wide gyro filter puts the white region of the ADEV curve down at
  // ~0.02 s, so a 20 s record pins N within a few percent on every axis
  // (in offline runs at the default 10 Hz, 60 s left some axes without a -1/2 line).
  // The filter has unit gain at DC: N is the fused measurement's either way.
  const std::string conf = config_file(d, "[fusion]\ngyro_bandwidth = 90\n");
  auto daemon = start_daemon(d, {"--simulate", "--config", conf});
  const std::string rec = d.path("rec.csv");
  const Result r = run(d, {"record", "--seconds", "20", "-o", rec, "--socket", daemon->socket_path()}, 40s);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");  // stderr is not a terminal: no progress, no drops
  const auto t = load_csv(rec);
  EXPECT_EQ(t.names, kFusedColumns);
  // 20 s at 200 Hz; under TSan on a machine at load 8 the daemon kept 3949.
  EXPECT_NEAR(static_cast<double>(column(t, "t").size()), 4000, 100);

  const Result a = run(d, {"allan", "-i", rec, "--columns", "gyro_x,gyro_y,gyro_z", "-o", d.path("adev.csv")});
  ASSERT_EQ(a.status, 0) << a.err;
  int found = 0;
  for (const std::string& line : lines_of(a.out)) {
    std::istringstream row(line);
    std::string name, n;
    row >> name >> n;
    if (name.rfind("gyro_", 0) != 0) continue;
    ++found;
    ASSERT_NE(n, "<") << "no white-noise region for " << line;
    EXPECT_NEAR(std::stod(n), kFusedGyroNoiseDensity, 0.1 * kFusedGyroNoiseDensity) << line;
  }
  EXPECT_EQ(found, 3) << a.out;
}

TEST(ClientCommands, EveryClientCommandSaysInOneLineThatTheDaemonIsNotRunning) {
  TempDir d;
  const std::string sock = d.path("nobody-here.sock");
  const std::vector<std::vector<std::string>> commands = {
      {"stream"}, {"stream", "--format", "csv"}, {"status"}, {"status", "--json"}, {"set", "decimate", "2"},
      {"record", "--seconds", "1", "-o", d.path("never.csv")}, {"top"}, {"top", "--once"}};
  for (auto args : commands) {
    const std::string cmd = args[0];
    args.insert(args.end(), {"--socket", sock});
    const Result r = run(d, args, 10s);
    EXPECT_EQ(r.status, 69) << cmd;
    EXPECT_EQ(r.err, "imufuse " + cmd + ": imufused is not running (no socket at " + sock + ")\n");
    EXPECT_EQ(r.out, "") << cmd;
  }
  EXPECT_FALSE(std::filesystem::exists(d.path("never.csv")));
}

TEST(ClientCommands, RecordStoppedBySignalLeavesACompleteCsv) {
  TempDir d;
  auto daemon = start_daemon(d);
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string rec = d.path("rec-" + std::to_string(sig) + ".csv");
    Child c(d, imufuse_args({"record", "--seconds", "30", "--raw", "-o", rec, "--socket", daemon->socket_path()}));
    std::this_thread::sleep_for(1500ms);
    c.signal(sig);
    // Generous: under ASan on a loaded 2-core machine the exit took over 5 s.
    const Result r = c.finish(30s);
    EXPECT_EQ(r.status, 0) << r.err;
    const std::string text = imufuse::test::read_file(rec);
    ASSERT_FALSE(text.empty());
    EXPECT_EQ(text.back(), '\n');
    const auto t = load_csv(rec);
    ASSERT_EQ(t.names.size(), kFusedColumns.size() + 4 * 7);
    EXPECT_GT(column(t, "t").size(), 150u);
    for (const auto& col : t.columns)
      for (double v : col) ASSERT_TRUE(std::isfinite(v));  // no short last row
    // fuse reads it back as a raw recording.
    const Result f = run(d, {"fuse", "-i", rec, "-o", d.path("fused.csv"), "--rate", "200",
                             "--gyro-noise-density", "1.8e-4", "--accel-noise-density", "4.7e-3"});
    EXPECT_EQ(f.status, 0) << f.err;
  }
}

TEST(ClientCommands, TopShowsRatesSensorsFusedValuesAndResiduals) {
  TempDir d;
  auto daemon = start_daemon(d);
  const Result r = run(d, {"top", "--once", "--socket", daemon->socket_path()}, 10s);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos);  // --once: a plain frame
  for (const char* want : {"stream rate  ", "sim backend", "in use       0 1 2 3   (4 of 4 sensors)", "gyro deg/s",
                           "gyro rad/s", "accel m/s^2", "residuals: sensor - fused", "drops",
                           "timing       last ", " s: cycle jitter p99 ", "sample to clients p99 "})
    EXPECT_NE(r.out.find(want), std::string::npos) << "no '" << want << "' in\n" << r.out;
  int sensor_rows = 0;
  for (const std::string& line : lines_of(r.out)) {
    std::istringstream row(line);
    std::string index, model, state1, state2;
    row >> index >> model >> state1 >> state2;
    if (model != "mpu9150") continue;
    ++sensor_rows;
    EXPECT_EQ(state1 + " " + state2, "ok -") << "health and why";
    double residual = 0;
    int n = 0;
    while (row >> residual) {
      EXPECT_LT(std::abs(residual), 0.5) << line;  // deg/s and m/s^2: noise, no bias in the default array
      ++n;
    }
    EXPECT_EQ(n, 6) << line;
  }
  EXPECT_EQ(sensor_rows, 4) << r.out;

  // Not a terminal: frame after frame until Ctrl-C.
  Child c(d, imufuse_args({"top", "--interval", "0.2", "--socket", daemon->socket_path()}));
  std::this_thread::sleep_for(1200ms);
  c.signal(SIGINT);
  const Result live = c.finish(5s);
  EXPECT_EQ(live.status, 0) << live.err;
  std::size_t frames = 0;
  for (std::size_t p = 0; (p = live.out.find("imufuse top: ", p)) != std::string::npos; ++p) ++frames;
  EXPECT_GE(frames, 3u) << live.out;
}

TEST(ClientCommands, StreamEndsCleanlyWhenStdoutClosesOrOnCtrlC) {
  TempDir d;
  auto daemon = start_daemon(d);
  {
    Child c(d, imufuse_args({"stream", "--socket", daemon->socket_path()}), true);
    char buf[256];
    ASSERT_GT(::read(c.pipe(), buf, sizeof buf), 0);
    c.close_pipe();  // like `imufuse stream | head -1`
    const Result r = c.finish(5s);
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
  }
  {
    Child c(d, imufuse_args({"stream", "--format", "csv", "--socket", daemon->socket_path()}));
    std::this_thread::sleep_for(1500ms);  // past start-up, even in a sanitizer build
    c.signal(SIGINT);
    const Result r = c.finish(5s);
    EXPECT_EQ(r.status, 0) << r.err;
    ASSERT_FALSE(r.out.empty());
    EXPECT_EQ(r.out.back(), '\n');  // the last row is whole
    EXPECT_GT(lines_of(r.out).size(), 50u);
  }
}
