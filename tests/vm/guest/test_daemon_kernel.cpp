// The whole imufused in the guest, on real kernel interfaces: the four
// adapters of imufuse_i2c_stub through /dev/i2c-N, and the bit-banged buses
// on gpio-sim with the wire-level slaves and data-ready edges. What a user
// sees is checked with the user's own tools: `imufuse status` shows every
// sensor in use, and `imufuse stream` returns what the registers hold.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "gpio_sim_chip.hpp"
#include "guest_support.hpp"
#include "temp_dir.hpp"

namespace imufuse::vmtest {
namespace {

using namespace std::chrono_literals;
using json = nlohmann::json;

constexpr double kGyroPerLsb = std::numbers::pi / 180.0 / 16.4;  // ±2000 °/s
constexpr double kAccelPerLsb = 9.80665 / 8192.0;                // ±4 g

std::string sensor_tables(int n) {
  std::string s;
  for (int i = 0; i < n; ++i) {
    s += "[[sensor]]\nbus = " + std::to_string(i) +
         "\naddress = 0x68\nmodel = \"mpu9150\"\ngyro_range_dps = 2000\naccel_range_g = 4\ndlpf = 3\n"
         "gyroscope_noise_density = 1.8e-4\naccelerometer_noise_density = 0.0048\n";
  }
  return s;
}

// Polls `imufuse status` until it reports `want` sensors in use.
std::string wait_for_sensors_in_use(const std::string& socket, int want, std::chrono::seconds limit) {
  const std::string needle = std::to_string(want) + ", " + std::to_string(want) + " in use";
  std::string out;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    out = run_output(guest_binary("imufuse") + " status --socket " + socket + " 2>&1");
    if (out.find(needle) != std::string::npos) return out;
    std::this_thread::sleep_for(250ms);
  }
  return out;
}

std::vector<json> stream_samples(const std::string& socket, int count) {
  int status = -1;
  const std::string out = run_output("timeout 60 " + guest_binary("imufuse") + " stream --socket " + socket +
                                         " --format json --raw --count " + std::to_string(count),
                                     &status);
  EXPECT_EQ(status, 0) << out;
  std::vector<json> samples;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) samples.push_back(json::parse(line));
  }
  return samples;
}

// The data registers of bus b: every bus its own values, so a bus read into
// the wrong sensor shows. The feeder adds (k & 1) to every axis so that
// neither the driver nor the health gate sees a frozen sensor, and counts the
// temperature up.
MpuCounts bus_counts(int b, unsigned k) {
  const auto d = static_cast<std::int16_t>(k & 1U);
  MpuCounts c;
  c.accel = {static_cast<std::int16_t>(400 + 100 * b + d), static_cast<std::int16_t>(-300 - 50 * b + d),
             static_cast<std::int16_t>(8192 + 10 * b + d)};
  c.temp = static_cast<std::int16_t>(-2000 + static_cast<int>(k % 1000));
  c.gyro = {static_cast<std::int16_t>(20 + 5 * b + d), static_cast<std::int16_t>(-40 - 5 * b + d),
            static_cast<std::int16_t>(60 + 5 * b + d)};
  return c;
}

class StubFeeder {
 public:
  explicit StubFeeder(std::vector<std::string> devs) : devs_(std::move(devs)) {
    for (std::size_t b = 0; b < devs_.size(); ++b) {
      i2c_write_registers(devs_[b], 0x68, 0x75, {0x68});  // WHO_AM_I of an MPU-9150
      feed(static_cast<int>(b), 0);
    }
    thread_ = std::thread([this] {
      for (unsigned k = 1; !stop_; ++k) {
        for (std::size_t b = 0; b < devs_.size(); ++b) feed(static_cast<int>(b), k);
        std::this_thread::sleep_for(2ms);
      }
    });
  }
  ~StubFeeder() {
    stop_ = true;
    thread_.join();
  }

 private:
  void feed(int b, unsigned k) {
    const auto bytes = bus_counts(b, k).bytes();
    i2c_write_registers(devs_[static_cast<std::size_t>(b)], 0x68, 0x3B, {bytes.begin(), bytes.end()});
  }
  std::vector<std::string> devs_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(Daemon, I2cDevBackendOnFourStubAdaptersServesTheirRegisters) {
  load_module("imufuse_i2c_stub", "adapters=4");
  const auto devs = adapters_named("imufuse-i2c-stub ");
  ASSERT_EQ(devs.size(), 4U);
  {
    StubFeeder feeder(devs);
    test::TempDir dir;
    std::string conf = "[acquisition]\nbackend = \"i2cdev\"\nrate = 50\n[acquisition.i2cdev]\nbuses = [";
    for (std::size_t b = 0; b < devs.size(); ++b) conf += (b ? ", \"" : "\"") + devs[b] + "\"";
    // The feeder's toggle runs at 500 Hz and the daemon reads at 50: in phase,
    // every read sees the same parity, and the health model would take the
    // identical triads for a stuck sensor. Not what this test is about.
    conf += "]\n[fusion]\nstuck_samples = 0\n" + sensor_tables(4);
    test::write_file(dir.path("imufused.conf"), conf);
    test::DaemonProcess daemon(guest_binary("imufused"), {"--config", dir.path("imufused.conf")},
                               dir.dir().string());

    const std::string status = wait_for_sensors_in_use(daemon.socket_path(), 4, 30s);
    ASSERT_NE(status.find("4, 4 in use"), std::string::npos) << status << "\n" << daemon.log();
    EXPECT_NE(status.find("i2cdev"), std::string::npos) << status;
    std::this_thread::sleep_for(1s);  // the 10 Hz filter settles on the constant input

    const auto samples = stream_samples(daemon.socket_path(), 25);
    ASSERT_EQ(samples.size(), 25U);
    for (const auto& s : samples) {
      ASSERT_EQ(s.at("class"), "IMU");
      EXPECT_EQ(s.at("used").get<int>(), 15) << s.dump();
      std::array<double, 3> gyro_mean{}, accel_mean{};
      for (int b = 0; b < 4; ++b) {
        const auto& r = s.at("raw").at(b);
        const MpuCounts want = bus_counts(b, 0);
        for (int a = 0; a < 3; ++a) {
          const double g = r.at("gyro").at(a).get<double>(), x = r.at("accel").at(a).get<double>();
          // Each axis is its register's count, or one more (the feeder's toggle).
          EXPECT_NEAR(g, (want.gyro[a] + 0.5) * kGyroPerLsb, 0.51 * kGyroPerLsb) << "bus " << b << " gyro " << a;
          EXPECT_NEAR(x, (want.accel[a] + 0.5) * kAccelPerLsb, 0.51 * kAccelPerLsb) << "bus " << b << " accel " << a;
          gyro_mean[a] += g / 4;
          accel_mean[a] += x / 4;
        }
      }
      // Equal noise densities: the fused value is the filtered mean of the four.
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(s.at("gyro").at(a).get<double>(), gyro_mean[a], 1.0 * kGyroPerLsb) << s.dump();
        EXPECT_NEAR(s.at("accel").at(a).get<double>(), accel_mean[a], 1.0 * kAccelPerLsb) << s.dump();
      }
    }
    daemon.signal(SIGTERM);
    EXPECT_EQ(daemon.wait(10s), 0) << daemon.log();
  }
  unload_module("imufuse_i2c_stub");
}

// The wire-level slaves as their own process, on a gpio-sim chip: started,
// and "ready" read from their stdout, in the constructor.
class WireSlaveProcess {
 public:
  WireSlaveProcess(const GpioSimChip& chip, const std::string& args) {
    const std::string cmd = guest_binary("imufuse_vm_wire_slave") + " --chip " + chip.chip_name() + " " + args +
                            " & echo $!; wait";
    pipe_ = ::popen(cmd.c_str(), "r");
    if (!pipe_) throw std::runtime_error("cannot start " + cmd);
    // Two lines, in either order: the shell's $! and the slaves' "ready".
    bool ready = false;
    for (int i = 0; i < 2; ++i) {
      char line[64] = {};
      if (!std::fgets(line, sizeof line, pipe_)) throw std::runtime_error("the wire slaves did not get ready");
      if (std::string(line) == "ready\n") ready = true;
      else pid_ = std::atoi(line);
    }
    if (!ready || pid_ <= 0) throw std::runtime_error("the wire slaves did not get ready");
  }
  ~WireSlaveProcess() {
    if (pid_ > 0) ::kill(pid_, SIGTERM);
    if (pipe_) ::pclose(pipe_);
  }

 private:
  FILE* pipe_ = nullptr;
  pid_t pid_ = -1;
};

TEST(Daemon, GpioBackendOnGpioSimWithWireSlavesAndDataReady) {
  GpioSimChip chip("daemon", 32);
  // The board layout of etc/imufused.conf, INT lines included.
  const std::string scl = "17,22,5,13", sda = "27,23,6,19", ints = "24,25,12,16";
  for (unsigned line : {24U, 25U, 12U, 16U}) chip.set_pull(line, false);
  // The slaves' reader on the daemon's CPU above its priority: every line
  // operation of the master is answered before its next (docs/vm-tests.md).
  WireSlaveProcess slaves(chip, "--cpu 0 --scl " + scl + " --sda " + sda + " --int " + ints + " --int-hz 10");
  test::TempDir dir;
  const std::string conf = "[acquisition]\nbackend = \"gpio\"\nrate = 10\ndata_ready = \"int\"\n"
                           "[acquisition.gpio]\nchip = \"" + chip.chip_name() + "\"\n"
                           "scl = [" + scl + "]\nsda = [" + sda + "]\nint = [" + ints + "]\n"
                           "bias_pull_up = true\nclock_hz = 10000\nstretch_timeout = 2.0\n"
                           "[realtime]\npriority = 0\n[fusion]\ngyro_bandwidth = 2.0\naccel_bandwidth = 2.0\n" +
                           sensor_tables(4);
  test::write_file(dir.path("imufused.conf"), conf);
  // The bring-up runs before the acquisition thread exists: the whole daemon
  // goes on CPU 0, where the slaves answer each line operation at once. The
  // master spins through its bit timing, so it runs without SCHED_FIFO here,
  // or the I/O thread would never get CPU 0.
  // Bring-up at the slaves' pace takes seconds, so the socket is waited for here.
  test::DaemonProcess daemon("/bin/taskset",
                             {"-c", "0", guest_binary("imufused"), "--verbose", "--config", dir.path("imufused.conf")},
                             dir.dir().string(), {}, true, false);

  const std::string status = wait_for_sensors_in_use(daemon.socket_path(), 4, 90s);
  ASSERT_NE(status.find("4, 4 in use"), std::string::npos) << status << "\n" << daemon.log();
  EXPECT_NE(status.find("gpio"), std::string::npos) << status;

  // The slaves' MPUs lie still: +1 g on z, the rest zero, each axis with
  // -4..+3 counts of the simulator's deterministic noise.
  const auto samples = stream_samples(daemon.socket_path(), 8);
  ASSERT_EQ(samples.size(), 8U) << daemon.log();
  for (const auto& s : samples) {
    EXPECT_EQ(s.at("used").get<int>(), 15) << s.dump();
    for (int b = 0; b < 4; ++b) {
      const auto& r = s.at("raw").at(b);
      for (int a = 0; a < 3; ++a) {
        const double one_g = a == 2 ? 8192.0 : 0.0;
        EXPECT_NEAR(r.at("accel").at(a).get<double>(), (one_g - 0.5) * kAccelPerLsb, 3.51 * kAccelPerLsb)
            << "bus " << b << " accel " << a;
        EXPECT_NEAR(r.at("gyro").at(a).get<double>(), -0.5 * kGyroPerLsb, 3.51 * kGyroPerLsb) << "bus " << b;
      }
      EXPECT_NEAR(r.at("temp").get<double>(), 25.0, 0.05) << "bus " << b;
    }
    EXPECT_NEAR(s.at("accel").at(2).get<double>(), 9.80665, 4.0 * kAccelPerLsb) << s.dump();
  }
  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(20s), 0) << daemon.log();
}

// `imufuse probe` brings the same adapters up with its own opener.
TEST(Daemon, ProbeI2cBackendReadsTheStubAdapters) {
  load_module("imufuse_i2c_stub", "adapters=4");
  const auto devs = adapters_named("imufuse-i2c-stub ");
  ASSERT_EQ(devs.size(), 4U);
  {
    StubFeeder feeder(devs);
    std::string list;
    for (const auto& d : devs) list += (list.empty() ? "" : ",") + d;
    int status = -1;
    const std::string out =
        run_output("timeout 60 " + guest_binary("imufuse") + " probe --backend i2c:" + list + " --samples 3 2>&1", &status);
    EXPECT_EQ(status, 0) << out;
    EXPECT_NE(out.find("sample 2: skew"), std::string::npos) << out;
    EXPECT_NE(out.find("over 4 sensors"), std::string::npos) << out;
    EXPECT_NE(out.find("worst start skew between adapters"), std::string::npos) << out;
    for (int b = 0; b < 4; ++b) {
      // The probe prints gyro in rad/s with five decimals: bus b's x axis.
      const double gx = (bus_counts(b, 0).gyro[0] + 0.5) * kGyroPerLsb;
      char lo[32], hi[32];
      std::snprintf(lo, sizeof lo, "gyro %+.5f", gx - 0.5 * kGyroPerLsb);
      std::snprintf(hi, sizeof hi, "gyro %+.5f", gx + 0.5 * kGyroPerLsb);
      const std::string bus = "  bus " + std::to_string(b) + ": t ";
      const auto at = out.find(bus);
      ASSERT_NE(at, std::string::npos) << out;
      const std::string line = out.substr(at, out.find('\n', at) - at);
      EXPECT_TRUE(line.find(lo) != std::string::npos || line.find(hi) != std::string::npos) << line << " vs " << lo;
    }
  }
  unload_module("imufuse_i2c_stub");
}

}  // namespace
}  // namespace imufuse::vmtest
