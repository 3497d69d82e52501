// The MPU driver on the register-level simulator.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "imufuse/drivers/bus_lane.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "imufuse/drivers/sim/sim_register_bus.hpp"
#include "wire_rig.hpp"

namespace imufuse::drivers::test {
namespace {

using sim::SimMpu;
using sim::SimRegisterBus;

// Steps the driver in virtual time until it runs or fails; returns the time taken.
std::uint64_t bring_up(MpuDriver& d, std::uint64_t now = 0) {
  const std::uint64_t t0 = now;
  for (int i = 0; i < 50 && !d.running() && d.state() != MpuState::failed; ++i) now = std::max(now, d.step(now));
  return now - t0;
}

struct Rig {
  explicit Rig(MpuModel model, MpuSettings s = {}, MpuModel hint = MpuModel::mpu6050)
      : mpu(model), bus(mpu), driver(bus, hint, s) {}
  SimMpu mpu;
  SimRegisterBus bus;
  MpuDriver driver;
};

TEST(MpuDriver, BringsUpAfterTheResetDelayAndWritesTheTable) {
  Rig rig(MpuModel::mpu6050);
  const std::uint64_t took = bring_up(rig.driver);
  ASSERT_TRUE(rig.driver.running()) << mpu_state_name(rig.driver.state());
  EXPECT_GE(took, 100000000U) << "H_RESET needs 100 ms";
  const MpuConfigTable table = rig.driver.config();
  for (const auto& e : table.entries()) EXPECT_EQ(rig.mpu.peek(e.reg), e.value) << int(e.reg);
  EXPECT_EQ(rig.mpu.peek(mpu::reg::SMPLRT_DIV), 4) << "1 kHz / 200 Hz - 1";
  EXPECT_EQ(rig.mpu.peek(mpu::reg::GYRO_CONFIG), 0x18) << "±2000 °/s";
  EXPECT_EQ(rig.mpu.peek(mpu::reg::ACCEL_CONFIG), 0x08) << "±4 g";
  EXPECT_EQ(rig.driver.counters().bad_transfer, 0U);
  EXPECT_EQ(rig.driver.counters().reset, 0U);
  MpuSample s;
  EXPECT_TRUE(rig.driver.read(s));
  EXPECT_NEAR(s.accel[2], 9.80665, 0.01);
  EXPECT_NEAR(s.temp_c, 25.0, 0.02);
}

struct ModelCase {
  MpuModel model;
  std::uint8_t who_am_i;
  bool accel_config2;
};

class EveryModel : public ::testing::TestWithParam<ModelCase> {};

TEST_P(EveryModel, IsIdentifiedByWhoAmI) {
  const auto c = GetParam();
  // The 0x68 parts are told apart by the caller's hint, the others by WHO_AM_I alone.
  const MpuModel hint = c.who_am_i == 0x68 ? c.model : MpuModel::mpu6050;
  Rig rig(c.model, {}, hint);
  bring_up(rig.driver);
  ASSERT_TRUE(rig.driver.running());
  EXPECT_EQ(rig.driver.who_am_i(), c.who_am_i);
  EXPECT_EQ(rig.driver.model(), c.model);
  bool has_config2 = false;
  const MpuConfigTable table = rig.driver.config();
  for (const auto& e : table.entries()) has_config2 |= e.reg == mpu::reg::ACCEL_CONFIG2;
  EXPECT_EQ(has_config2, c.accel_config2);
}

INSTANTIATE_TEST_SUITE_P(Family, EveryModel,
                         ::testing::Values(ModelCase{MpuModel::mpu6000, 0x68, false},
                                           ModelCase{MpuModel::mpu6050, 0x68, false},
                                           ModelCase{MpuModel::mpu9150, 0x68, false},
                                           ModelCase{MpuModel::mpu6500, 0x70, true},
                                           ModelCase{MpuModel::mpu9250, 0x71, true},
                                           ModelCase{MpuModel::mpu9255, 0x73, true}));

TEST(MpuDriver, WrongWhoAmIFailsBringUp) {
  Rig rig(MpuModel::mpu6050);
  rig.mpu.faults().who_am_i = 0x12;
  bring_up(rig.driver);
  EXPECT_EQ(rig.driver.state(), MpuState::failed);
  EXPECT_EQ(rig.driver.failure(), MpuFailure::wrong_who_am_i);
  EXPECT_EQ(rig.driver.who_am_i(), 0x12);
}

TEST(MpuDriver, SensorThatDoesNotAnswerFailsWithNackCounted) {
  Rig rig(MpuModel::mpu6050);
  rig.mpu.faults().nack = true;
  bring_up(rig.driver);
  EXPECT_EQ(rig.driver.failure(), MpuFailure::no_answer);
  EXPECT_EQ(rig.driver.counters().nack, 3U);
  EXPECT_EQ(rig.driver.counters().bad_transfer, 3U);
}

// A bus that corrupts one register on its way in: the read-back must catch it.
class CorruptingBus final : public RegisterBus {
 public:
  CorruptingBus(RegisterBus& inner, std::uint8_t reg) : inner_(inner), reg_(reg) {}
  Transfer write_register(std::uint8_t a, std::uint8_t r, std::uint8_t v) override {
    return inner_.write_register(a, r, r == reg_ ? static_cast<std::uint8_t>(v ^ 0x10) : v);
  }
  Transfer read_registers(std::uint8_t a, std::uint8_t r, std::span<std::uint8_t> out) override {
    return inner_.read_registers(a, r, out);
  }

 private:
  RegisterBus& inner_;
  std::uint8_t reg_;
};

TEST(MpuDriver, ReadBackVerificationRejectsAWrongRegister) {
  SimMpu mpu(MpuModel::mpu6050);
  SimRegisterBus sim_bus(mpu);
  CorruptingBus bus(sim_bus, mpu::reg::GYRO_CONFIG);
  MpuDriver driver(bus, MpuModel::mpu6050, {});
  for (std::uint64_t now = 0, i = 0; i < 10; ++i) now = driver.step(now);
  EXPECT_FALSE(driver.running());
  EXPECT_EQ(driver.failure(), MpuFailure::config_rejected);
  EXPECT_GE(driver.counters().register_mismatch, 3U);
}

TEST(MpuDriver, SilentResetIsFoundByTheRecheckAndReinitialised) {
  Rig rig(MpuModel::mpu9250);  // powers up awake, so only the table re-check can tell
  bring_up(rig.driver);
  ASSERT_TRUE(rig.driver.running());
  rig.mpu.silent_reset();
  MpuSample s;
  std::size_t cycles = 0;
  while (rig.driver.running() && cycles < 2 * rig.driver.config().size()) {
    rig.driver.read(s);
    ++cycles;
  }
  EXPECT_FALSE(rig.driver.running());
  EXPECT_LE(cycles, rig.driver.config().size()) << "one entry per cycle covers the table";
  EXPECT_EQ(rig.driver.counters().register_mismatch, 1U);
  EXPECT_EQ(rig.driver.counters().reset, 1U);
  bring_up(rig.driver, 1000000000);
  ASSERT_TRUE(rig.driver.running());
  EXPECT_EQ(rig.mpu.peek(mpu::reg::GYRO_CONFIG), 0x18);
  EXPECT_TRUE(rig.driver.read(s));
}

// Counts the one-byte reads (the re-checks) on their way to the part, and
// can fail the next sample burst.
class CheckCountingBus final : public RegisterBus {
 public:
  explicit CheckCountingBus(RegisterBus& inner) : inner_(inner) {}
  Transfer write_register(std::uint8_t a, std::uint8_t r, std::uint8_t v) override { return inner_.write_register(a, r, v); }
  Transfer read_registers(std::uint8_t a, std::uint8_t r, std::span<std::uint8_t> out) override {
    if (out.size() == 1) ++checks;
    if (out.size() == 14 && fail_next) {
      fail_next = false;
      return {BusStatus::nack, 0, 0};
    }
    return inner_.read_registers(a, r, out);
  }
  int checks = 0;
  bool fail_next = false;

 private:
  RegisterBus& inner_;
};

TEST(MpuDriver, ReChecksAtItsRateAndRightAfterAFailedRead) {
  SimMpu mpu(MpuModel::mpu9250);  // powers up awake, so only the table re-check can tell
  SimRegisterBus sim_bus(mpu);
  CheckCountingBus bus(sim_bus);
  MpuSettings st;
  st.recheck_hz = 10;  // at 200 Hz: one entry every 20 read cycles
  MpuDriver driver(bus, MpuModel::mpu6050, st);
  bring_up(driver);
  ASSERT_TRUE(driver.running());
  MpuSample s;
  bus.checks = 0;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(driver.read(s));
  EXPECT_EQ(bus.checks, 5) << "cycles 1, 21, 41, 61 and 81";
  bus.fail_next = true;
  EXPECT_FALSE(driver.read(s));
  EXPECT_EQ(bus.checks, 6) << "a failed read is followed by a re-check at once";
  // A silent reset is still found, within one pass over the table.
  mpu.silent_reset();
  const std::size_t pass = 20 * driver.config().size();
  std::size_t cycles = 0;
  while (driver.running() && cycles < 2 * pass) {
    driver.read(s);
    ++cycles;
  }
  EXPECT_FALSE(driver.running());
  EXPECT_LE(cycles, pass);
  EXPECT_EQ(driver.counters().register_mismatch, 1U);
}

TEST(MpuDriver, SilentResetOfASleepyPartIsFoundToo) {
  Rig rig(MpuModel::mpu6050);  // resets into SLEEP: the data freeze as well
  bring_up(rig.driver);
  rig.mpu.silent_reset();
  MpuSample s;
  for (int i = 0; i < 12 && rig.driver.running(); ++i) rig.driver.read(s);
  EXPECT_FALSE(rig.driver.running());
  EXPECT_EQ(rig.driver.counters().reset, 1U);
  bring_up(rig.driver, 1000000000);
  EXPECT_TRUE(rig.driver.running());
}

TEST(MpuDriver, AWholeFrozenSampleResetsThePartOnItsFrozenSamplesthRepeat) {
  for (std::uint16_t frozen : {2, 4, 7}) {
    MpuSettings st;
    st.frozen_samples = frozen;
    Rig rig(MpuModel::mpu6050, st);
    bring_up(rig.driver);
    MpuSample s;
    ASSERT_TRUE(rig.driver.read(s));  // the first sample of the run to come
    rig.mpu.faults().stuck_data = true;
    int valid = 0, reads = 0;
    while (rig.driver.running() && reads < 100) {
      valid += rig.driver.read(s);
      ++reads;
    }
    // frozen samples in a row, the first included: the last one resets.
    EXPECT_EQ(reads, frozen - 1) << frozen;
    EXPECT_EQ(valid, frozen - 2) << frozen;
    EXPECT_EQ(rig.driver.counters().stuck, 1U);
    EXPECT_EQ(rig.driver.counters().reset, 1U);
  }
}

TEST(MpuDriver, FrozenSamplesZeroLeavesFrozenDataToTheFusion) {
  MpuSettings st;
  st.frozen_samples = 0;
  Rig rig(MpuModel::mpu6050, st);
  bring_up(rig.driver);
  MpuSample s;
  ASSERT_TRUE(rig.driver.read(s));
  rig.mpu.faults().stuck_data = true;
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(rig.driver.read(s)) << i;
  EXPECT_TRUE(rig.driver.running());
  EXPECT_EQ(rig.driver.counters().stuck, 0U);
}

TEST(MpuDriver, BusyBusGivesInvalidSamplesAndBadTransfers) {
  Rig rig(MpuModel::mpu6050);
  bring_up(rig.driver);
  rig.mpu.faults().bus_busy = true;
  MpuSample s;
  EXPECT_FALSE(rig.driver.read(s));
  EXPECT_EQ(s.status, BusStatus::busy);
  EXPECT_EQ(rig.driver.counters().bad_transfer, 2U) << "sample and re-check";
  EXPECT_EQ(rig.driver.counters().nack, 0U);
}

TEST(MpuDriver, DecodesKnownRegisterValuesExactly) {
  MpuSettings s;
  s.gyro_range = GyroRange::dps2000;
  s.accel_range = AccelRange::g4;
  Rig rig(MpuModel::mpu6050, s);
  rig.mpu.set_data_source([](std::uint64_t k) {
    MpuRaw r;
    r.accel = {8192, -4096, static_cast<std::int16_t>(2048 + k)};
    r.temp = -521;
    r.gyro = {164, -1640, 0};
    return r;
  });
  bring_up(rig.driver);
  MpuSample out;
  ASSERT_TRUE(rig.driver.read(out));
  EXPECT_DOUBLE_EQ(out.accel[0], 9.80665);
  EXPECT_DOUBLE_EQ(out.accel[1], -9.80665 / 2);
  EXPECT_DOUBLE_EQ(out.accel[2], 9.80665 / 4);
  EXPECT_DOUBLE_EQ(out.gyro[0], 10.0 * kPi / 180.0);
  EXPECT_DOUBLE_EQ(out.gyro[1], -100.0 * kPi / 180.0);
  EXPECT_DOUBLE_EQ(out.temp_c, -521 / 340.0 + 36.53);
  EXPECT_LE(out.t_start_ns, out.t_end_ns);
  EXPECT_GT(out.t_start_ns, 0U);
}

TEST(MpuScale, DatasheetSensitivitiesForEveryRange) {
  const double lsb_dps[] = {131.0, 65.5, 32.8, 16.4};
  const double lsb_g[] = {16384, 8192, 4096, 2048};
  for (int r = 0; r < 4; ++r) {
    const auto sc = make_mpu_scale(MpuModel::mpu9250, static_cast<GyroRange>(r), static_cast<AccelRange>(r));
    EXPECT_DOUBLE_EQ(sc.gyro_rad_s_per_lsb, kPi / 180.0 / lsb_dps[r]);
    EXPECT_DOUBLE_EQ(sc.accel_m_s2_per_lsb, 9.80665 / lsb_g[r]);
  }
  MpuSample out;
  MpuRaw raw;
  raw.temp = 1000;
  decode_mpu_sample(raw, make_mpu_scale(MpuModel::mpu9250, GyroRange::dps250, AccelRange::g2), out);
  EXPECT_DOUBLE_EQ(out.temp_c, 1000 / 333.87 + 21.0);
}

TEST(MpuDriver, Ak8975ThroughTheBypassWithAsaAdjustment) {
  MpuSettings s;
  s.magnetometer = true;
  Rig rig(MpuModel::mpu9150, s, MpuModel::mpu9150);
  rig.mpu.magnetometer().set_asa({128, 0xC0, 0x40});  // adjust x1, x1.25, x0.75
  rig.mpu.magnetometer().set_field_ut({30.0, -60.0, 15.0});
  bring_up(rig.driver);
  ASSERT_TRUE(rig.driver.running());
  ASSERT_TRUE(rig.driver.has_magnetometer());
  EXPECT_EQ(rig.driver.magnetometer_asa()[1], 0xC0);
  EXPECT_TRUE(rig.mpu.peek(mpu::reg::INT_PIN_CFG) & mpu::bit::I2C_BYPASS_EN);
  MagSample m;
  ASSERT_TRUE(rig.driver.read_magnetometer(m));
  // Within one adjusted LSB of the field the part saw.
  // In the MPU's axes: x = y of the AK8975, y = its x, z = minus its z.
  EXPECT_NEAR(m.field[0], -60e-6, 0.375e-6);
  EXPECT_NEAR(m.field[1], 30e-6, 0.3e-6);
  EXPECT_NEAR(m.field[2], -15e-6, 0.225e-6);
  const auto scale = rig.driver.magnetometer_scale();
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(m.field[i], m.raw[i] * scale[i]);
  EXPECT_TRUE(rig.driver.read_magnetometer(m)) << "the next single measurement was started";
}

TEST(MpuDriver, MagnetometerAbsentOnA6050IsNotAnError) {
  MpuSettings s;
  s.magnetometer = true;
  Rig rig(MpuModel::mpu6050, s, MpuModel::mpu9150);
  bring_up(rig.driver);
  EXPECT_TRUE(rig.driver.running());
  EXPECT_FALSE(rig.driver.has_magnetometer());
}

}  // namespace
}  // namespace imufuse::drivers::test
