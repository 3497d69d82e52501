// The /dev/i2c-N backend against the real kernel's i2c-dev (issue 11 item 3).
// On the stock i2c-stub, which has no master_xfer, the backend must take its
// SMBus I2C-block fallback; on imufuse_i2c_stub it uses I2C_RDWR, and four
// adapters are read in parallel by I2cDevParallelBus's per-adapter workers.
// Last, the MpuDriver brings a sensor up over it. The register maps are
// preloaded, and writes checked, through raw SMBus ioctls of this file's own,
// so the backend under test is never its own witness.
//
// Every test loads its stub and unloads it (the I2cDev fixture): each starts
// from a zeroed register map, whatever ran before it. Buses are locals of the
// test bodies, so their descriptors are closed before the module goes: an
// open /dev/i2c-N holds the adapter, and modprobe -r would refuse.
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <ctime>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "gpio_sim_chip.hpp"
#include "guest_support.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/mpu_sample.hpp"

namespace imufuse::vmtest {
namespace {

using namespace imufuse::drivers;

using SampleBytes = std::array<std::uint8_t, mpu::kSampleBytes>;

constexpr const char* kStockStubName = "SMBus stub driver";  // i2c-stub's adapter name
constexpr std::size_t kPatchedAdapters = 4;

// A second client of the adapter, independent of I2cDevBus: SMBus byte-data
// transfers to one address, and I2C_FUNCS and I2C_RDWR as the kernel answers
// them. Every call returns >= 0 or -errno.
class RawSmbus {
 public:
  RawSmbus(const std::string& dev, std::uint8_t address) : fd_(::open(dev.c_str(), O_RDWR | O_CLOEXEC)) {
    if (fd_ >= 0 && ::ioctl(fd_, I2C_SLAVE, static_cast<unsigned long>(address)) < 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~RawSmbus() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawSmbus(const RawSmbus&) = delete;
  RawSmbus& operator=(const RawSmbus&) = delete;

  bool is_open() const { return fd_ >= 0; }

  int write_byte(std::uint8_t reg, std::uint8_t value) const {
    i2c_smbus_data data{};
    data.byte = value;
    return smbus(I2C_SMBUS_WRITE, reg, &data);
  }
  int read_byte(std::uint8_t reg) const {
    i2c_smbus_data data{};
    const int rc = smbus(I2C_SMBUS_READ, reg, &data);
    return rc < 0 ? rc : data.byte;
  }
  int write_bytes(std::uint8_t reg, std::span<const std::uint8_t> values) const {
    for (std::size_t i = 0; i < values.size(); ++i)
      if (const int rc = write_byte(static_cast<std::uint8_t>(reg + i), values[i]); rc < 0) return rc;
    return 0;
  }
  unsigned long functionality() const {
    unsigned long funcs = 0;
    return ::ioctl(fd_, I2C_FUNCS, &funcs) < 0 ? 0 : funcs;
  }
  // A plain write-then-read, the call I2cDevBus makes when it can.
  int rdwr_read(std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) const {
    i2c_msg msgs[2] = {{address, 0, 1, &reg}, {address, I2C_M_RD, static_cast<__u16>(out.size()), out.data()}};
    i2c_rdwr_ioctl_data data{msgs, 2};
    return ::ioctl(fd_, I2C_RDWR, &data) < 0 ? -errno : 0;
  }

 private:
  int smbus(std::uint8_t rw, std::uint8_t reg, i2c_smbus_data* data) const {
    i2c_smbus_ioctl_data args{rw, reg, I2C_SMBUS_BYTE_DATA, data};
    return ::ioctl(fd_, I2C_SMBUS, &args) < 0 ? -errno : 0;
  }

  int fd_ = -1;
};

// A distinct, known sample per bus: every word differs between buses, and
// the words cover both signs and the extremes of an s16.
MpuRaw sample_for(std::size_t bus) {
  const auto b = static_cast<int>(bus);
  MpuRaw r;
  r.accel = {static_cast<std::int16_t>(1000 + b), static_cast<std::int16_t>(-2000 - 100 * b),
             static_cast<std::int16_t>(16384 - b)};
  r.temp = static_cast<std::int16_t>(-1234 + 10 * b);
  r.gyro = {static_cast<std::int16_t>(131 * (b + 1)), static_cast<std::int16_t>(-32768 + b),
            static_cast<std::int16_t>(32767 - 1000 * b)};
  return r;
}

SampleBytes bytes_of(const MpuRaw& raw) {
  SampleBytes b{};
  encode_mpu_raw(raw, b);
  return b;
}

// WHO_AM_I of an MPU-6050 and the 14 data bytes, as the part would hold them.
void preload_mpu(const RawSmbus& raw, const MpuRaw& sample) {
  ASSERT_EQ(raw.write_byte(mpu::reg::WHO_AM_I, mpu::who_am_i::MPU6050), 0);
  const SampleBytes b = bytes_of(sample);
  ASSERT_EQ(raw.write_bytes(mpu::reg::ACCEL_XOUT_H, b), 0);
}

void sleep_until_ns(std::uint64_t t) {
  const timespec ts{static_cast<time_t>(t / 1000000000ULL), static_cast<long>(t % 1000000000ULL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

class I2cDev : public ::testing::Test {
 protected:
  void TearDown() override {
    if (!module_.empty()) {
      EXPECT_NO_THROW(unload_module(module_));
    }
  }

  // The stock stub with one chip at 0x68: its /dev/i2c-N, or "".
  std::string load_stock_stub() {
    load("i2c-stub", "chip_addr=0x68");
    const auto devs = adapters_named(kStockStubName);
    if (devs.size() != 1) ADD_FAILURE() << devs.size() << " adapters named '" << kStockStubName << "'";
    return devs.size() == 1 ? devs[0] : "";
  }

  // imufuse_i2c_stub's adapters "imufuse-i2c-stub 0..3", in that order.
  std::vector<std::string> load_patched_stub() {
    load("imufuse_i2c_stub", "adapters=" + std::to_string(kPatchedAdapters));
    return adapters_named("imufuse-i2c-stub ");
  }

 private:
  void load(const std::string& module, const std::string& params) {
    load_module(module, params);
    module_ = module;
  }

  std::string module_;
};

TEST_F(I2cDev, StockStubIsReadThroughTheSmbusBlockFallback) {
  const std::string dev = load_stock_stub();
  ASSERT_FALSE(dev.empty());
  RawSmbus raw(dev, mpu::kAddress);
  ASSERT_TRUE(raw.is_open()) << dev;
  const MpuRaw sample = sample_for(0);
  ASSERT_NO_FATAL_FAILURE(preload_mpu(raw, sample));

  // The kernel's side of the choice: no plain I2C, and I2C_RDWR refused.
  EXPECT_EQ(raw.functionality() & I2C_FUNC_I2C, 0U);
  std::uint8_t probe = 0;
  EXPECT_EQ(raw.rdwr_read(mpu::kAddress, mpu::reg::WHO_AM_I, std::span(&probe, 1)), -EOPNOTSUPP);

  I2cDevBus bus;
  ASSERT_EQ(bus.open(dev), 0);
  EXPECT_EQ(bus.method(), I2cMethod::smbus_block) << i2c_method_name(bus.method());
  EXPECT_EQ(bus.functionality(), raw.functionality());

  std::uint8_t who = 0;
  ASSERT_TRUE(bus.read_registers(mpu::kAddress, mpu::reg::WHO_AM_I, std::span(&who, 1)).ok()) << bus.last_error();
  EXPECT_EQ(who, mpu::who_am_i::MPU6050);
  SampleBytes got{};
  const Transfer t = bus.read_registers(mpu::kAddress, mpu::reg::ACCEL_XOUT_H, got);
  ASSERT_TRUE(t.ok()) << bus_status_name(t.status) << " errno " << bus.last_error();
  EXPECT_LE(t.t_start_ns, t.t_end_ns);
  EXPECT_EQ(got, bytes_of(sample));

  // A write through the backend, read back by the other client.
  ASSERT_TRUE(bus.write_register(mpu::kAddress, mpu::reg::SMPLRT_DIV, 0x27).ok()) << bus.last_error();
  EXPECT_EQ(raw.read_byte(mpu::reg::SMPLRT_DIV), 0x27);

  // A burst over the 32-byte SMBus limit comes back whole, in two calls.
  std::array<std::uint8_t, 40> want{}, burst{};
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = static_cast<std::uint8_t>(0xA0 + i);
  ASSERT_EQ(raw.write_bytes(0x00, want), 0);
  ASSERT_TRUE(bus.read_registers(mpu::kAddress, 0x00, burst).ok()) << bus.last_error();
  EXPECT_EQ(burst, want);
}

TEST_F(I2cDev, PatchedStubReadsFourAdaptersInParallel) {
  const std::vector<std::string> n = load_patched_stub();
  ASSERT_EQ(n.size(), kPatchedAdapters);
  std::vector<std::unique_ptr<I2cDevBus>> buses;
  std::vector<I2cDevBus*> ptrs;
  for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
    RawSmbus raw(n[b], mpu::kAddress);
    ASSERT_TRUE(raw.is_open()) << n[b];
    EXPECT_NE(raw.functionality() & I2C_FUNC_I2C, 0U) << n[b];
    ASSERT_NO_FATAL_FAILURE(preload_mpu(raw, sample_for(b)));
    buses.push_back(std::make_unique<I2cDevBus>());
    ASSERT_EQ(buses.back()->open(n[b]), 0) << n[b];
    EXPECT_EQ(buses.back()->method(), I2cMethod::rdwr) << n[b];
    ptrs.push_back(buses.back().get());
  }
  I2cDevParallelBus parallel(ptrs);
  ASSERT_EQ(parallel.bus_count(), kPatchedAdapters);

  // Many transactions, so the skew is a distribution and not one draw.
  constexpr int kRounds = 200;
  constexpr std::uint32_t kAll = (1U << kPatchedAdapters) - 1U;
  std::array<std::uint8_t, kPatchedAdapters * mpu::kSampleBytes> out{};
  std::array<Transfer, kPatchedAdapters> results{};
  std::vector<std::uint64_t> skews, spans;
  for (int round = 0; round < kRounds; ++round) {
    out.fill(0);
    const std::uint64_t t0 = monotonic_ns();
    parallel.read_registers(kAll, mpu::kAddress, mpu::reg::ACCEL_XOUT_H, mpu::kSampleBytes, out, results);
    const std::uint64_t t1 = monotonic_ns();
    for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
      ASSERT_TRUE(results[b].ok()) << "round " << round << " bus " << b << ": " << bus_status_name(results[b].status);
      ASSERT_GE(results[b].t_start_ns, t0);
      ASSERT_LE(results[b].t_end_ns, t1);
      SampleBytes got{};
      std::copy_n(out.begin() + static_cast<std::ptrdiff_t>(b * mpu::kSampleBytes), got.size(), got.begin());
      ASSERT_EQ(got, bytes_of(sample_for(b))) << "round " << round << " bus " << b;
    }
    EXPECT_EQ(parallel.last_skew_ns(), start_skew_ns(results));
    skews.push_back(parallel.last_skew_ns());
    spans.push_back(t1 - t0);
  }
  std::sort(skews.begin(), skews.end());
  std::sort(spans.begin(), spans.end());
  const auto pct = [](const std::vector<std::uint64_t>& v, double p) {
    return static_cast<double>(v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))]) / 1000.0;
  };
  std::printf("[ skew     ] start skew over %d parallel 14-byte reads of %zu adapters: min %.1f us, "
              "median %.1f us, p99 %.1f us, max %.1f us (max_skew_ns %llu); whole transaction median %.1f us, "
              "max %.1f us\n",
              kRounds, kPatchedAdapters, pct(skews, 0), pct(skews, 0.5), pct(skews, 0.99), pct(skews, 1.0),
              static_cast<unsigned long long>(parallel.max_skew_ns()), pct(spans, 0.5), pct(spans, 1.0));
  EXPECT_EQ(parallel.max_skew_ns(), skews.back());
  // Sane: the starts lie inside the transaction (checked above), and the
  // typical spread is thread wake-up time, not one bus waiting for another.
  EXPECT_LT(pct(skews, 0.5), 5000.0) << "median skew, us";
  EXPECT_LT(pct(skews, 1.0), 50000.0) << "max skew, us";

  // A parallel write, one value per bus, read back by the other client.
  const std::array<std::uint8_t, kPatchedAdapters> values{0x11, 0x22, 0x33, 0x44};
  parallel.write_register(kAll, mpu::kAddress, mpu::reg::SMPLRT_DIV, values, results);
  for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
    EXPECT_TRUE(results[b].ok()) << "bus " << b;
    RawSmbus raw(n[b], mpu::kAddress);
    EXPECT_EQ(raw.read_byte(mpu::reg::SMPLRT_DIV), values[b]) << "bus " << b;
  }
}

TEST_F(I2cDev, MissingDeviceIsANackOnEveryBusAndTheBusesStayUsable) {
  const std::vector<std::string> n = load_patched_stub();
  ASSERT_EQ(n.size(), kPatchedAdapters);
  std::vector<std::unique_ptr<I2cDevBus>> buses;
  std::vector<I2cDevBus*> ptrs;
  for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
    RawSmbus raw(n[b], mpu::kAddress);
    ASSERT_NO_FATAL_FAILURE(preload_mpu(raw, sample_for(b)));
    buses.push_back(std::make_unique<I2cDevBus>());
    ASSERT_EQ(buses.back()->open(n[b]), 0);
    ptrs.push_back(buses.back().get());
  }
  I2cDevParallelBus parallel(ptrs);
  constexpr std::uint32_t kAll = (1U << kPatchedAdapters) - 1U;
  std::array<std::uint8_t, kPatchedAdapters * mpu::kSampleBytes> out{};
  std::array<Transfer, kPatchedAdapters> results{};

  const std::uint64_t t0 = monotonic_ns();
  parallel.read_registers(kAll, mpu::kAddressAlt, mpu::reg::ACCEL_XOUT_H, mpu::kSampleBytes, out, results);
  const std::uint64_t took = monotonic_ns() - t0;
  for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
    EXPECT_EQ(results[b].status, BusStatus::nack) << "bus " << b << ": " << bus_status_name(results[b].status);
    EXPECT_EQ(buses[b]->last_error(), ENXIO) << "bus " << b;
  }
  EXPECT_EQ(parallel.last_skew_ns(), 0U) << "no bus succeeded, so there is no skew to measure";
  EXPECT_LT(took, 1000000000ULL) << "a NACK is an answer, not a timeout";

  parallel.read_registers(kAll, mpu::kAddress, mpu::reg::WHO_AM_I, 1, std::span(out).first(kPatchedAdapters),
                          results);
  for (std::size_t b = 0; b < kPatchedAdapters; ++b) {
    EXPECT_TRUE(results[b].ok()) << "bus " << b;
    EXPECT_EQ(out[b], mpu::who_am_i::MPU6050) << "bus " << b;
  }
}

// The stub is plain memory: H_RESET stays set in PWR_MGMT_1 after the reset
// write, but the driver never polls it (it waits the datasheet's 100 ms), and
// the configuration table, written and read back, reads back as written.
// So bring-up reaches running, as on a part. A memory map's data never
// changes, though: after frozen_samples equal bursts the driver would call
// the part stuck and reset it, so this test takes one sample.
TEST_F(I2cDev, MpuDriverBringsUpOverThePatchedStub) {
  const std::vector<std::string> n = load_patched_stub();
  ASSERT_EQ(n.size(), kPatchedAdapters);
  RawSmbus raw(n[0], mpu::kAddress);
  const MpuRaw sample = sample_for(2);
  ASSERT_NO_FATAL_FAILURE(preload_mpu(raw, sample));
  I2cDevBus bus;
  ASSERT_EQ(bus.open(n[0]), 0);

  MpuDriver driver(bus, MpuModel::mpu6050, MpuSettings{});
  const std::uint64_t start = monotonic_ns();
  const std::uint64_t deadline = start + 3000000000ULL;
  int steps = 0;
  for (std::uint64_t next = start; !driver.running() && monotonic_ns() < deadline; ++steps) {
    sleep_until_ns(next);
    next = driver.step(monotonic_ns());
  }
  const double took_ms = static_cast<double>(monotonic_ns() - start) / 1e6;
  std::printf("[ bring-up ] %s after %d steps, %.1f ms; failure %d, register mismatches %llu\n",
              mpu_state_name(driver.state()), steps, took_ms, static_cast<int>(driver.failure()),
              static_cast<unsigned long long>(driver.counters().register_mismatch));
  ASSERT_TRUE(driver.running()) << mpu_state_name(driver.state());
  EXPECT_GE(took_ms, mpu::kResetDelayUs / 1000.0) << "the driver waits out the reset";
  EXPECT_EQ(driver.who_am_i(), mpu::who_am_i::MPU6050);
  EXPECT_EQ(driver.counters().bad_transfer, 0U);
  const MpuConfigTable table = driver.config();
  for (const RegisterSetting& e : table.entries())
    EXPECT_EQ(raw.read_byte(e.reg), e.value) << "register 0x" << std::hex << int{e.reg};

  MpuSample s;
  ASSERT_TRUE(driver.read(s)) << bus_status_name(s.status);
  EXPECT_EQ(s.status, BusStatus::ok);
  EXPECT_EQ(s.raw.accel, sample.accel);
  EXPECT_EQ(s.raw.temp, sample.temp);
  EXPECT_EQ(s.raw.gyro, sample.gyro);
  EXPECT_NEAR(s.accel[2], sample.accel[2] * driver.scale().accel_m_s2_per_lsb, 1e-9);
}

}  // namespace imufuse::vmtest
