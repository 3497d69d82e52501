// The /dev/i2c-N backend against the ioctl-level fake kernel.
#include <gtest/gtest.h>

#include <memory>

#include "fake_i2c_kernel.hpp"
#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"
#include "imufuse/drivers/sim/virtual_clock.hpp"

namespace imufuse::drivers::test {
namespace {

struct OneAdapter {
  OneAdapter() : kernel(1), sys(kernel.syscalls()), bus(sys) {
    kernel.adapter(0).path = "/dev/i2c-1";
    kernel.adapter(0).device = &mpu;
    mpu.set_data_source([](std::uint64_t) {
      MpuRaw r;
      r.accel = {1, 2, 3};
      r.temp = 4;
      r.gyro = {5, 6, -7};
      return r;
    });
  }
  sim::SimMpu mpu{MpuModel::mpu6050};
  FakeI2cKernel kernel;
  I2cSyscalls sys;
  I2cDevBus bus;
};

TEST(I2cDevBus, RdwrWriteThenReadWithRepeatedStart) {
  OneAdapter f;
  ASSERT_EQ(f.bus.open("/dev/i2c-1"), 0);
  EXPECT_EQ(f.bus.method(), I2cMethod::rdwr);
  EXPECT_TRUE(f.bus.write_register(0x68, mpu::reg::PWR_MGMT_1, 0x01).ok());
  EXPECT_EQ(f.mpu.peek(mpu::reg::PWR_MGMT_1), 0x01);
  std::array<std::uint8_t, 14> b{};
  const Transfer t = f.bus.read_registers(0x68, mpu::reg::ACCEL_XOUT_H, b);
  ASSERT_TRUE(t.ok());
  EXPECT_LE(t.t_start_ns, t.t_end_ns);
  const MpuRaw raw = parse_mpu_raw(b);
  EXPECT_EQ(raw.accel[2], 3);
  EXPECT_EQ(raw.gyro[2], -7);
  // Two messages in one I2C_RDWR: write the register, then read with I2C_M_RD.
  EXPECT_EQ(f.kernel.adapter(0).rdwr_calls.load(), 2);
  ASSERT_EQ(f.kernel.adapter(0).last_rdwr_flags.size(), 2U);
  EXPECT_EQ(f.kernel.adapter(0).last_rdwr_flags[0], 0);
  EXPECT_EQ(f.kernel.adapter(0).last_rdwr_flags[1], I2C_M_RD);
  EXPECT_EQ(f.kernel.adapter(0).smbus_calls.load(), 0);
}

TEST(I2cDevBus, SmbusBlockFallbackWhenTheAdapterLacksPlainI2c) {
  OneAdapter f;
  f.kernel.adapter(0).funcs = I2C_FUNC_SMBUS_BYTE_DATA | I2C_FUNC_SMBUS_I2C_BLOCK;
  ASSERT_EQ(f.bus.open("/dev/i2c-1"), 0);
  EXPECT_EQ(f.bus.method(), I2cMethod::smbus_block);
  EXPECT_TRUE(f.bus.write_register(0x68, mpu::reg::PWR_MGMT_1, 0x01).ok());
  std::array<std::uint8_t, 14> b{};
  ASSERT_TRUE(f.bus.read_registers(0x68, mpu::reg::ACCEL_XOUT_H, b).ok());
  EXPECT_EQ(parse_mpu_raw(b).gyro[1], 6);
  EXPECT_EQ(f.kernel.adapter(0).slave, 0x68);
  EXPECT_EQ(f.kernel.adapter(0).rdwr_calls.load(), 0);
  EXPECT_EQ(f.kernel.adapter(0).smbus_calls.load(), 2) << "one byte-data write, one I2C-block read";
  // Bursts over the 32-byte SMBus limit are split.
  std::array<std::uint8_t, 40> big{};
  EXPECT_TRUE(f.bus.read_registers(0x68, 0x00, big).ok());
  EXPECT_EQ(f.kernel.adapter(0).smbus_calls.load(), 4);
}

TEST(I2cDevBus, AdapterWithNeitherMethodIsRefused) {
  OneAdapter f;
  f.kernel.adapter(0).funcs = I2C_FUNC_SMBUS_QUICK;
  EXPECT_EQ(f.bus.open("/dev/i2c-1"), -EOPNOTSUPP);
}

TEST(I2cDevBus, OpenErrorsComeBackAsErrno) {
  OneAdapter f;
  EXPECT_EQ(f.bus.open("/dev/i2c-7"), -ENOENT);
  f.kernel.adapter(0).open_error = EACCES;
  EXPECT_EQ(f.bus.open("/dev/i2c-1"), -EACCES);
}

TEST(I2cDevBus, TransferErrorsMapToStatuses) {
  OneAdapter f;
  ASSERT_EQ(f.bus.open("/dev/i2c-1"), 0);
  std::uint8_t v = 0;
  f.mpu.faults().nack = true;
  EXPECT_EQ(f.bus.read_registers(0x68, mpu::reg::WHO_AM_I, std::span(&v, 1)).status, BusStatus::nack);
  EXPECT_EQ(f.bus.last_error(), ENXIO);
  f.kernel.adapter(0).nack_errno = EREMOTEIO;
  EXPECT_EQ(f.bus.read_registers(0x68, mpu::reg::WHO_AM_I, std::span(&v, 1)).status, BusStatus::nack);
  f.mpu.faults().nack = false;
  f.kernel.adapter(0).transfer_error = ETIMEDOUT;
  EXPECT_EQ(f.bus.write_register(0x68, mpu::reg::PWR_MGMT_1, 0).status, BusStatus::timeout);
  f.kernel.adapter(0).transfer_error = EIO;
  EXPECT_EQ(f.bus.write_register(0x68, mpu::reg::PWR_MGMT_1, 0).status, BusStatus::io_error);
  f.kernel.adapter(0).transfer_error = 0;
  EXPECT_TRUE(f.bus.read_registers(0x68, mpu::reg::WHO_AM_I, std::span(&v, 1)).ok());
  EXPECT_EQ(v, 0x68);
  EXPECT_EQ(f.bus.last_error(), 0);
}

TEST(I2cDevBus, AddressClaimedByAKernelDriverIsBusyOnSmbus) {
  OneAdapter f;
  f.kernel.adapter(0).funcs = I2C_FUNC_SMBUS_BYTE_DATA | I2C_FUNC_SMBUS_I2C_BLOCK;
  f.kernel.adapter(0).address_claimed = true;
  ASSERT_EQ(f.bus.open("/dev/i2c-1"), 0);
  std::uint8_t v = 0;
  EXPECT_EQ(f.bus.read_registers(0x68, mpu::reg::WHO_AM_I, std::span(&v, 1)).status, BusStatus::busy);
  EXPECT_EQ(f.bus.last_error(), EBUSY);
}

TEST(I2cDevBus, MpuDriverBringsUpOverIt) {
  OneAdapter f;
  f.mpu.set_data_source(nullptr);
  ASSERT_EQ(f.bus.open("/dev/i2c-1"), 0);
  MpuDriver d(f.bus, MpuModel::mpu6050, {});
  std::uint64_t now = 0;
  for (int i = 0; i < 10 && !d.running(); ++i) now = d.step(now);
  ASSERT_TRUE(d.running());
  MpuSample s;
  EXPECT_TRUE(d.read(s));
  EXPECT_NEAR(s.accel[2], 9.80665, 0.01);
}

struct FourAdapters {
  FourAdapters() : kernel(4), sys(kernel.syscalls()) {
    for (std::size_t b = 0; b < 4; ++b) {
      mpus.push_back(std::make_unique<sim::SimMpu>(MpuModel::mpu9250, 0x68, static_cast<std::uint32_t>(b + 1)));
      kernel.adapter(b).path = "/dev/i2c-" + std::to_string(b + 1);
      kernel.adapter(b).device = mpus.back().get();
      buses.push_back(std::make_unique<I2cDevBus>(sys));
      EXPECT_EQ(buses.back()->open(kernel.adapter(b).path), 0);
      ptrs.push_back(buses.back().get());
    }
    parallel = std::make_unique<I2cDevParallelBus>(ptrs);
  }
  std::vector<std::unique_ptr<sim::SimMpu>> mpus;
  FakeI2cKernel kernel;
  I2cSyscalls sys;
  std::vector<std::unique_ptr<I2cDevBus>> buses;
  std::vector<I2cDevBus*> ptrs;
  std::unique_ptr<I2cDevParallelBus> parallel;
};

TEST(I2cDevParallelBus, ReadsEveryBusInParallelAndMeasuresTheSkew) {
  FourAdapters f;
  std::array<std::uint8_t, 4> who{};
  std::array<Transfer, 4> results{};
  for (int i = 0; i < 50; ++i) {
    f.parallel->read_registers(0b1111, 0x68, mpu::reg::WHO_AM_I, 1, who, results);
    for (int b = 0; b < 4; ++b) {
      ASSERT_TRUE(results[b].ok());
      EXPECT_EQ(who[b], 0x71);
    }
  }
  EXPECT_EQ(f.parallel->last_skew_ns(), start_skew_ns(results));
  EXPECT_GE(f.parallel->max_skew_ns(), f.parallel->last_skew_ns());
  // Thread wake-up spread on a loaded 2-core machine: generous, but bounded.
  EXPECT_LT(f.parallel->last_skew_ns(), 50000000U);
  for (int b = 0; b < 4; ++b) EXPECT_EQ(f.kernel.adapter(b).rdwr_calls.load(), 50);
}

TEST(I2cDevParallelBus, OneFailingBusLeavesTheOthersAndLockstepReadingWorks) {
  FourAdapters f;
  const auto specs = one_sensor_per_bus(4, MpuModel::mpu6050, MpuSettings{});
  SensorArray sensors(*f.parallel, std::span(specs.data(), 4));
  sim::VirtualClock clock;
  sensors.bring_up(clock);
  ASSERT_EQ(sensors.running_mask(), 0b1111U);
  std::array<MpuSample, 4> out{};
  EXPECT_EQ(sensors.read(out), 0b1111U);
  f.kernel.adapter(2).transfer_error = ETIMEDOUT;
  EXPECT_EQ(sensors.read(out), 0b1011U);
  EXPECT_EQ(out[2].status, BusStatus::timeout);
  EXPECT_EQ(sensors.counters(2).bad_transfer, 2U);
  EXPECT_NEAR(out[3].accel[2], 9.80665, 0.01);
}

TEST(I2cDevParallelBus, WorkersTakeTheSchedulingTheyAreGiven) {
  FourAdapters f;
  std::array<std::uint8_t, 4> who{};
  std::array<Transfer, 4> results{};
  // The workers start with the policy of the thread that made them.
  const int own = sched_getscheduler(0);
  f.parallel->read_registers(0b1111, 0x68, mpu::reg::WHO_AM_I, 1, who, results);
  for (int b = 0; b < 4; ++b) EXPECT_EQ(f.kernel.adapter(b).rdwr_policy.load(), own);
  // SCHED_BATCH and SCHED_IDLE need no privilege, so this part runs everywhere.
  const int other = own == SCHED_BATCH ? SCHED_IDLE : SCHED_BATCH;
  ASSERT_EQ(f.parallel->set_worker_scheduling(other, 0), 0);
  f.parallel->read_registers(0b1111, 0x68, mpu::reg::WHO_AM_I, 1, who, results);
  for (int b = 0; b < 4; ++b) EXPECT_EQ(f.kernel.adapter(b).rdwr_policy.load(), other) << "bus " << b;
  // An impossible request is reported, not ignored.
  EXPECT_EQ(f.parallel->set_worker_scheduling(SCHED_FIFO, 1000), EINVAL);
}

TEST(I2cDevParallelBus, WorkersCanRunAtTheCyclesFifoPriority) {
  FourAdapters f;
  const int e = f.parallel->set_worker_scheduling(SCHED_FIFO, 1);
  if (e == EPERM) GTEST_SKIP() << "SCHED_FIFO not permitted here (no CAP_SYS_NICE / RLIMIT_RTPRIO)";
  ASSERT_EQ(e, 0);
  std::array<std::uint8_t, 4> who{};
  std::array<Transfer, 4> results{};
  f.parallel->read_registers(0b1111, 0x68, mpu::reg::WHO_AM_I, 1, who, results);
  for (int b = 0; b < 4; ++b) EXPECT_EQ(f.kernel.adapter(b).rdwr_policy.load(), SCHED_FIFO) << "bus " << b;
}

}  // namespace
}  // namespace imufuse::drivers::test
