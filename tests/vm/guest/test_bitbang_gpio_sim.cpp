// The whole bit-bang path on the real GPIO ABI: the lockstep engine on a
// GpiodLinePort (libgpiod, the GPIO character device, gpiolib's open-drain
// emulation) against wire-level MPU slaves on gpio-sim, with the board's line
// layout from etc/imufused.conf. The slaves answer through sysfs, far slower
// than the clock, by stretching it: this is the test of the engine's stretch
// path on a kernel.
#include <sched.h>
#include <signal.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "daemon_process.hpp"
#include "gpio_sim_chip.hpp"
#include "gpio_sim_wire_slave.hpp"
#include "guest_support.hpp"
#include "imufuse/drivers/bitbang_engine.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/mpu_sample.hpp"
#include "ioctl_count.hpp"
#include "temp_dir.hpp"

namespace imufuse::vmtest {
namespace {

using drivers::BusStatus;
using drivers::Transfer;
namespace mpu = drivers::mpu;
using Engine = drivers::BitBangEngine<drivers::GpiodLinePort>;

// etc/imufused.conf, [acquisition.gpio]: scl, sda and the commented-out int.
const std::vector<unsigned> kScl{17, 22, 5, 13};
const std::vector<unsigned> kSda{27, 23, 6, 19};
const std::vector<unsigned> kInt{24, 25, 12, 16};
constexpr unsigned kChipLines = 32;
constexpr std::size_t kBuses = 4;
constexpr std::uint32_t kAll = 0xF;
constexpr int kCpu = 0;  // the master's and the slaves'

// The target clock. Each gated bit runs at the slaves' pace (a few hundred Hz
// under TCG) whatever this says; it bounds the bits no gate holds up.
constexpr std::uint32_t kClockHz = 10000;

drivers::BitBangTiming guest_timing() {
  drivers::BitBangTiming t = drivers::BitBangTiming::for_rate(kClockHz);
  // A gated bit waits until the slave thread has run and answered through
  // sysfs: under TCG on a busy host many milliseconds, not the 1 ms default.
  t.stretch_timeout_ns = 2'000'000'000ULL;
  // Every poll logs an event per SCL line, which wakes the slaves and which
  // they must read through: polling faster than they answer buries the answer.
  t.stretch_poll_ns = 100'000;
  return t;
}

// Distinct per bus and per sample, with both signs and both bit levels in
// every byte position, so a bit from the wrong bus or a stale bit shows.
drivers::MpuRaw sample_for(std::size_t bus, std::uint64_t index) {
  const int k = static_cast<int>(bus) * 1000 + static_cast<int>(index) * 7;
  drivers::MpuRaw r;
  r.accel = {static_cast<std::int16_t>(0x1234 + k), static_cast<std::int16_t>(-0x2345 - k),
             static_cast<std::int16_t>(16384 - k)};
  r.temp = static_cast<std::int16_t>(-1500 + k);
  r.gyro = {static_cast<std::int16_t>(0x55AA ^ k), static_cast<std::int16_t>(-0x0F0F - k),
            static_cast<std::int16_t>(0x7F00 + k)};
  return r;
}

std::array<std::uint8_t, mpu::kSampleBytes> sample_bytes(std::size_t bus, std::uint64_t index) {
  std::array<std::uint8_t, mpu::kSampleBytes> out{};
  drivers::encode_mpu_raw(sample_for(bus, index), out);
  return out;
}

// Bus b's bytes of a lockstep burst, which the engine lays out bus after bus.
bool bytes_match(std::span<const std::uint8_t> burst, std::size_t b, std::span<const std::uint8_t> want) {
  return std::equal(want.begin(), want.end(), burst.begin() + static_cast<std::ptrdiff_t>(b * want.size()));
}

// Polls `done` until it holds or `limit` passes: for what the slave thread
// does after the master has moved on (the last STOP).
bool eventually(const std::function<bool()>& done, std::chrono::milliseconds limit = std::chrono::milliseconds(3000)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::string join(const std::vector<unsigned>& lines) {  // "17,22,5,13"
  std::string out;
  for (unsigned l : lines) {
    if (!out.empty()) out += ',';
    out += std::to_string(l);
  }
  return out;
}

drivers::GpiodPortConfig port_config(const GpioSimChip& chip) {
  drivers::GpiodPortConfig c;
  c.chip = chip.chip_name();
  c.scl = kScl;
  c.sda = kSda;
  c.pull_up = true;
  c.consumer = "imufuse-vm-bitbang";
  return c;
}

class BitBang : public ::testing::Test {
 protected:
  // The master runs in this thread, on the slaves' CPU (WireSlaveConfig::cpu).
  void SetUp() override {
    ASSERT_EQ(sched_getaffinity(0, sizeof saved_cpus_, &saved_cpus_), 0);
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(kCpu, &one);
    ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
  }

  // Slaves on the buses of `devices`, then the master on all four.
  void start(std::uint32_t devices) {
    WireSlaveConfig c;
    c.scl = kScl;
    c.sda = kSda;
    c.buses = devices;
    c.data = sample_for;
    c.cpu = kCpu;
    slave_ = std::make_unique<GpioSimWireSlave>(GpioSimLines::find(chip_.chip_name()), c);
    slave_->start();
    const auto opened = port_.open(port_config(chip_));
    ASSERT_TRUE(opened) << opened.message;
    engine_ = std::make_unique<Engine>(port_, guest_timing());
  }

  void TearDown() override {
    sched_setaffinity(0, sizeof saved_cpus_, &saved_cpus_);
    if (engine_) {
      const auto& s = engine_->stats();
      std::printf("[ engine   ] %llu transactions, %llu bits at %.0f Hz (target %u), %llu stretches, %llu timeouts\n",
                  static_cast<unsigned long long>(s.transactions), static_cast<unsigned long long>(s.bits),
                  s.achieved_hz(), engine_->timing().target_hz, static_cast<unsigned long long>(s.stretches),
                  static_cast<unsigned long long>(s.stretch_timeouts));
    }
    engine_.reset();
    port_.close();
    if (slave_) {
      const WireSlaveStats s = slave_->stats();
      std::printf("[ slave    ] %llu events, %llu pull writes, %llu gated rises, %llu ungated slave bits, %llu lost\n",
                  static_cast<unsigned long long>(s.events), static_cast<unsigned long long>(s.pull_writes),
                  static_cast<unsigned long long>(s.gated), static_cast<unsigned long long>(s.ungated),
                  static_cast<unsigned long long>(s.lost));
      EXPECT_EQ(slave_->error(), "");
      // Pinned beside the master, the slaves answer every read before the
      // next operation: no bit they drive can have been sampled ungated.
      EXPECT_EQ(s.ungated, 0U);
      EXPECT_EQ(s.lost, 0U);
      slave_->stop();
    }
  }

  // The MPU-9150 powers up asleep, and asleep it latches no samples.
  void wake(std::uint32_t mask, std::array<Transfer, kBuses>& res) {
    std::array<std::uint8_t, kBuses> pll{};
    pll.fill(mpu::bit::CLKSEL_PLL_GYRO_X);
    engine_->write_register(mask, mpu::kAddress, mpu::reg::PWR_MGMT_1, pll, res);
  }

  void expect_lockstep(const std::array<Transfer, kBuses>& res) {
    for (std::size_t b = 1; b < kBuses; ++b) {
      EXPECT_EQ(res[b].t_start_ns, res[0].t_start_ns) << "bus " << b;
      EXPECT_EQ(res[b].t_end_ns, res[0].t_end_ns) << "bus " << b;
    }
    EXPECT_LT(res[0].t_start_ns, res[0].t_end_ns);
  }

  cpu_set_t saved_cpus_{};
  GpioSimChip chip_{"bitbang", kChipLines};
  std::unique_ptr<GpioSimWireSlave> slave_;
  drivers::GpiodLinePort port_;
  std::unique_ptr<Engine> engine_;
};

TEST_F(BitBang, FourBusesLockstepWhoAmIAndBurst) {
  ASSERT_NO_FATAL_FAILURE(start(kAll));
  std::array<Transfer, kBuses> res{};
  std::array<std::uint8_t, kBuses> who{};
  const std::uint64_t before = drivers::monotonic_ns();
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::WHO_AM_I, 1, who, res);
  const std::uint64_t after = drivers::monotonic_ns();
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(who[b], 0x68) << "bus " << b;  // MPU-9150
  }
  expect_lockstep(res);
  EXPECT_LE(before, res[0].t_start_ns);
  EXPECT_LE(res[0].t_end_ns, after);

  wake(kAll, res);
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(slave_->peek(b, mpu::reg::PWR_MGMT_1), mpu::bit::CLKSEL_PLL_GYRO_X) << "bus " << b;
  }
  std::array<std::uint8_t, kBuses * mpu::kSampleBytes> burst{};
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::ACCEL_XOUT_H, mpu::kSampleBytes, burst, res);
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    // The burst from ACCEL_XOUT_H latched this bus's first sample.
    EXPECT_EQ(slave_->counts(b).samples, 1U) << "bus " << b;
    EXPECT_TRUE(bytes_match(burst, b, sample_bytes(b, 0))) << "bus " << b << " read other bytes than its MPU latched";
  }
  expect_lockstep(res);

  // Every slave followed every START, repeated START and STOP of the three
  // transactions.
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(slave_->counts(b).starts, 5U) << "bus " << b;
    EXPECT_TRUE(eventually([&] { return slave_->counts(b).stops == 3; }))
        << "bus " << b << ": " << slave_->counts(b).stops << " STOPs";
  }
  EXPECT_GT(engine_->stats().stretches, 0U) << "the slaves never stretched the clock";
  EXPECT_EQ(engine_->stats().stretch_timeouts, 0U);
}

TEST_F(BitBang, BusWithoutSlaveIsNackWhileOthersComplete) {
  ASSERT_NO_FATAL_FAILURE(start(0x7));
  ASSERT_FALSE(slave_->has_device(3));
  std::array<Transfer, kBuses> res{};
  std::array<std::uint8_t, kBuses> who{};
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::WHO_AM_I, 1, who, res);
  EXPECT_EQ(res[3].status, BusStatus::nack) << drivers::bus_status_name(res[3].status);
  for (std::size_t b = 0; b < 3; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(who[b], 0x68) << "bus " << b;
  }

  wake(kAll, res);
  EXPECT_EQ(res[3].status, BusStatus::nack) << drivers::bus_status_name(res[3].status);
  std::array<std::uint8_t, kBuses * mpu::kSampleBytes> burst{};
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::ACCEL_XOUT_H, mpu::kSampleBytes, burst, res);
  EXPECT_EQ(res[3].status, BusStatus::nack) << drivers::bus_status_name(res[3].status);
  for (std::size_t b = 0; b < 3; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_TRUE(bytes_match(burst, b, sample_bytes(b, 0))) << "bus " << b;
  }
  expect_lockstep(res);
}

// Each line operation is one ioctl over every line (issue 15), on the
// libgpiod API this build has, counted by the kernel, and a bit costs the
// same line operations on one bus as on four. The samples the engine takes
// while a slave stretches the clock (these slaves stretch nearly every bit:
// they answer through gpio-sim's sysfs) are the slaves' cost, not the
// engine's, and are left out of the per-bit figure.
TEST_F(BitBang, EachLineOperationIsOneIoctlWhateverTheNumberOfBuses) {
  ASSERT_NO_FATAL_FAILURE(start(kAll));
  std::array<Transfer, kBuses> res{};
  wake(kAll, res);
  double per_bit[2] = {};
  const std::uint32_t masks[2] = {0x1, kAll};
  for (int k = 0; k < 2; ++k) {
    std::array<std::uint8_t, kBuses * mpu::kSampleBytes> burst{};
    const auto& st = engine_->stats();
    vmtest::IoctlCount count;
    ASSERT_TRUE(count.start()) << count.error();
    const std::uint64_t calls0 = port_.calls(), bits0 = st.bits, polls0 = st.stretch_polls;
    engine_->read_registers(masks[k], mpu::kAddress, mpu::reg::ACCEL_XOUT_H, mpu::kSampleBytes, burst, res);
    const long ioctls = count.stop();
    const std::uint64_t calls = port_.calls() - calls0, bits = st.bits - bits0, polls = st.stretch_polls - polls0;
    ASSERT_GE(ioctls, 0) << count.error();
    EXPECT_EQ(res[0].status, BusStatus::ok) << drivers::bus_status_name(res[0].status);
    EXPECT_EQ(static_cast<std::uint64_t>(ioctls), calls) << "one ioctl a line operation, buses " << masks[k];
    ASSERT_GT(bits, 0U);
    per_bit[k] = static_cast<double>(calls - polls) / static_cast<double>(bits);
    std::printf("[ ioctls   ] buses 0x%x: %ld ioctls = %llu line operations, %llu of them stretch polls; "
                "%llu bits: %.3f a bit\n",
                masks[k], ioctls, static_cast<unsigned long long>(calls), static_cast<unsigned long long>(polls),
                static_cast<unsigned long long>(bits), per_bit[k]);
  }
  EXPECT_LE(per_bit[0], 4.0);
  EXPECT_DOUBLE_EQ(per_bit[0], per_bit[1]) << "four buses cost what one does";
}

TEST_F(BitBang, WriteRegisterThenReadItBackThroughTheWire) {
  ASSERT_NO_FATAL_FAILURE(start(kAll));
  for (std::size_t b = 0; b < kBuses; ++b) ASSERT_EQ(slave_->peek(b, mpu::reg::SMPLRT_DIV), 0) << "power-on value";
  // A different divider per bus: each bus's byte must reach its own MPU.
  const std::array<std::uint8_t, kBuses> div{7, 9, 11, 13};
  std::array<Transfer, kBuses> res{};
  engine_->write_register(kAll, mpu::kAddress, mpu::reg::SMPLRT_DIV, div, res);
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(slave_->peek(b, mpu::reg::SMPLRT_DIV), div[b]) << "bus " << b;
  }
  expect_lockstep(res);

  std::array<std::uint8_t, kBuses> back{};
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::SMPLRT_DIV, 1, back, res);
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(back[b], div[b]) << "bus " << b;
  }
}

// The same slaves as a program of their own (what the daemon's gpio backend
// runs against), with its data-ready pulses on the INT lines. It inherits this
// thread's CPU, as the master's, from the fork.
TEST_F(BitBang, WireSlaveProgramAnswersAndPulsesDataReady) {
  test::TempDir dir;
  test::DaemonProcess program(guest_binary("imufuse_vm_wire_slave"),
                              {"--chip-label", "bitbang", "--scl", join(kScl), "--sda", join(kSda), "--int", join(kInt),
                               "--int-hz", "50", "--cpu", std::to_string(kCpu)},
                              dir.dir().string(), {}, /*add_paths=*/false, /*wait_for_socket=*/false);
  ASSERT_TRUE(eventually([&] { return program.log().find("ready\n") != std::string::npos; },
                         std::chrono::milliseconds(10000)))
      << program.log();

  const std::uint64_t t0 = drivers::monotonic_ns();
  drivers::GpiodPortConfig c = port_config(chip_);
  c.data_ready = kInt;
  const auto opened = port_.open(c);
  ASSERT_TRUE(opened) << opened.message;
  engine_ = std::make_unique<Engine>(port_, guest_timing());
  std::array<Transfer, kBuses> res{};
  std::array<std::uint8_t, kBuses> who{};
  engine_->read_registers(kAll, mpu::kAddress, mpu::reg::WHO_AM_I, 1, who, res);
  for (std::size_t b = 0; b < kBuses; ++b) {
    EXPECT_EQ(res[b].status, BusStatus::ok) << "bus " << b << ": " << drivers::bus_status_name(res[b].status);
    EXPECT_EQ(who[b], 0x68) << "bus " << b;
  }

  // Rising edges on all four INT lines, stamped on CLOCK_MONOTONIC.
  std::uint32_t fired = 0;
  std::array<std::uint64_t, kBuses> stamps{};
  for (int round = 0; round < 50 && fired != kAll; ++round) {
    const int mask = port_.wait_data_ready(200'000'000ULL, stamps);
    ASSERT_GE(mask, 0) << "wait_data_ready: errno " << -mask;
    fired |= static_cast<std::uint32_t>(mask);
  }
  EXPECT_EQ(fired, kAll) << "INT lines that pulsed";
  const std::uint64_t t1 = drivers::monotonic_ns();
  for (std::size_t i = 0; i < kBuses; ++i) {
    EXPECT_GE(stamps[i], t0) << "INT " << i;
    EXPECT_LE(stamps[i], t1) << "INT " << i;
  }

  program.signal(SIGTERM);
  EXPECT_EQ(program.wait(std::chrono::milliseconds(5000)), 0) << program.log();
}

}  // namespace
}  // namespace imufuse::vmtest
