// The sensor-array engine: bring-up, the lockstep cycle with its re-check,
// re-initialisation and the specs it refuses, on both simulators.
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <vector>

#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"
#include "imufuse/drivers/sim/sim_bus_devices.hpp"
#include "imufuse/drivers/sim/virtual_clock.hpp"
#include "wire_rig.hpp"

namespace imufuse::drivers::test {
namespace {

constexpr std::uint64_t kCycleNs = 5000000;  // 200 Hz

// Cycles at 200 Hz in virtual time, recovering after each, until `mask`
// runs (or ten simulated seconds have passed); returns the cycles taken.
int cycle_until_running(SensorArray& a, sim::VirtualClock& clock, std::uint32_t mask) {
  std::array<MpuSample, SensorArray::kMaxSensors> out{};
  int k = 0;
  for (; k < 2000 && (a.running_mask() & mask) != mask; ++k) {
    clock.sleep_until(clock.now() + kCycleNs);
    a.read(out);
    a.recover(clock.now());
  }
  return k;
}

// N register-level parts of one model, one a bus, and the engine over them,
// brought up in virtual time when asked.
struct RegisterRig {
  RegisterRig(std::size_t n, MpuModel model)
      : sims(n, model), specs(one_sensor_per_bus(n, MpuModel::mpu6050, MpuSettings{})),
        array(sims.bus(), std::span(specs.data(), n)) {}
  void bring_up() { array.bring_up(clock); }

  sim::SimRegisterArray sims;
  std::array<SensorSpec, kMaxBuses> specs;
  SensorArray array;
  sim::VirtualClock clock;
};

TEST(SensorArray, BringsUpFourSensorsTogetherSoTheResetWaitsOverlap) {
  RegisterRig rig(4, MpuModel::mpu9250);
  auto& [sims, specs, a, clock] = rig;
  ASSERT_EQ(a.error(), SensorArrayError::none);
  rig.bring_up();
  EXPECT_TRUE(a.settled());
  EXPECT_EQ(a.running_mask(), 0b1111U);
  // One 100 ms H_RESET wait for all four, not four in a row.
  EXPECT_GE(clock.now(), 100000000U);
  EXPECT_LT(clock.now(), 200000000U);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(a.driver(i).model(), MpuModel::mpu9250);
}

TEST(SensorArray, ASilentResetIsFoundByTheRecheckAndTheSensorIsTakenBack) {
  RegisterRig rig(4, MpuModel::mpu9250);
  auto& [sims, specs, a, clock] = rig;
  rig.bring_up();
  std::array<MpuSample, 4> out{};
  ASSERT_EQ(a.read(out), 0b1111U);
  sims.mpu(1).silent_reset();
  // The re-check reads one table entry a cycle: the whole table within 12.
  for (int i = 0; i < 12 && a.running_mask() == 0b1111U; ++i) a.read(out);
  EXPECT_EQ(a.running_mask(), 0b1101U);
  EXPECT_EQ(a.read(out), 0b1101U);
  EXPECT_EQ(out[1].status, BusStatus::inactive) << "a sensor coming back up is not read";
  EXPECT_TRUE(out[0].valid);
  const int cycles = cycle_until_running(a, clock, 0b1111U);
  EXPECT_EQ(a.running_mask(), 0b1111U);
  EXPECT_GE(cycles, 20) << "the 100 ms reset wait, in 5 ms cycles";
  EXPECT_EQ(a.read(out), 0b1111U);
  EXPECT_EQ(a.counters(0).reset, 0U);
  EXPECT_EQ(a.counters(1).reset, 1U);
  EXPECT_GE(a.counters(1).register_mismatch, 1U);
}

TEST(SensorArray, RecoverStepsAtMostOneSensorACycle) {
  RegisterRig rig(2, MpuModel::mpu6050);
  auto& [sims, specs, a, clock] = rig;
  rig.bring_up();
  std::array<MpuSample, 2> out{};
  sims.mpu(0).silent_reset();
  sims.mpu(1).silent_reset();
  for (int i = 0; i < 12 && a.running_mask(); ++i) a.read(out);
  ASSERT_EQ(a.running_mask(), 0U);
  ASSERT_EQ(a.driver(0).state(), MpuState::reset);
  ASSERT_EQ(a.driver(1).state(), MpuState::reset);
  a.recover(clock.now());
  const int moved = (a.driver(0).state() != MpuState::reset) + (a.driver(1).state() != MpuState::reset);
  EXPECT_EQ(moved, 1) << "one driver step per cycle keeps the cycle short";
  a.recover(clock.now());
  EXPECT_NE(a.driver(0).state(), MpuState::reset);
  EXPECT_NE(a.driver(1).state(), MpuState::reset);
}

TEST(SensorArray, ASensorThatFailsBringUpIsTakenLaterWhenItAnswers) {
  RegisterRig rig(3, MpuModel::mpu6050);
  auto& [sims, specs, a, clock] = rig;
  sims.mpu(2).faults().nack = true;
  rig.bring_up();
  EXPECT_TRUE(a.settled());
  EXPECT_EQ(a.running_mask(), 0b011U);
  EXPECT_EQ(a.driver(2).failure(), MpuFailure::no_answer);
  EXPECT_EQ(a.last_failure(2), BusStatus::nack);
  EXPECT_EQ(a.last_failure(0), BusStatus::ok);
  EXPECT_EQ(a.counters(2).nack, a.counters(2).bad_transfer);
  EXPECT_GT(a.counters(2).nack, 0U);
  sims.mpu(2).faults().nack = false;
  const int cycles = cycle_until_running(a, clock, 0b111U);
  EXPECT_EQ(a.running_mask(), 0b111U);
  EXPECT_GE(cycles, 200) << "a part that was not there is looked for again after a second";
}

TEST(SensorArray, SensorsAtTwoAddressesAreTwoLockstepGroups) {
  // Buses 0 and 1 each carry a part at 0x68; bus 1 also one at 0x69.
  std::vector<std::unique_ptr<sim::SimMpu>> parts;
  parts.push_back(std::make_unique<sim::SimMpu>(MpuModel::mpu6050, 0x68, 1));
  parts.push_back(std::make_unique<sim::SimMpu>(MpuModel::mpu6050, 0x68, 2));
  parts.push_back(std::make_unique<sim::SimMpu>(MpuModel::mpu6050, 0x69, 3));
  sim::SimBusDevices bus1;
  bus1.add(parts[1].get());
  bus1.add(parts[2].get());
  std::array<sim::SimI2cDevice*, 2> devices{parts[0].get(), &bus1};
  sim::SimWirePort port(devices, false);
  BitBangBus<sim::SimWirePort> bus(port, BitBangTiming::for_rate(400000));
  std::array<SensorSpec, 3> specs{};
  specs[0].bus = 0;
  specs[1].bus = 1;
  specs[2].bus = 1;
  specs[2].address = 0x69;
  SensorArray a(bus, specs);
  ASSERT_EQ(a.error(), SensorArrayError::none);
  struct {
    sim::SimWirePort& p;
    std::uint64_t now() const { return p.now_ns(); }
    void sleep_until(std::uint64_t t) { p.wait_until_ns(t); }
  } clock{port};
  a.bring_up(clock);
  ASSERT_EQ(a.running_mask(), 0b111U);
  std::array<MpuSample, 3> out{};
  EXPECT_EQ(a.read(out), 0b111U);
  // Sensors 0 and 1 share the 0x68 burst; sensor 2 is read after it.
  EXPECT_EQ(out[0].t_start_ns, out[1].t_start_ns);
  EXPECT_GT(out[2].t_start_ns, out[1].t_end_ns);
  EXPECT_EQ(a.driver(2).address(), 0x69);
}

TEST(SensorArray, FourWireLevelSensorsHaveZeroSkew) {
  WireRig rig(4);
  const auto specs = one_sensor_per_bus(4, MpuModel::mpu9150, MpuSettings{});
  SensorArray a(*rig.bus, std::span(specs.data(), 4));
  a.bring_up(rig.array);
  ASSERT_EQ(a.running_mask(), 0b1111U);
  std::array<MpuSample, 4> out{};
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(a.read(out), 0b1111U);
    EXPECT_EQ(a.last_skew_ns(), 0U);
    for (int b = 0; b < 4; ++b) {
      EXPECT_EQ(out[b].t_start_ns, out[0].t_start_ns);
      EXPECT_NEAR(out[b].accel[2], 9.80665, 0.02);
    }
  }
}

TEST(SensorArray, MagnetometersAreReadInLockstepAtTheirOwnRate) {
  WireRig rig(4);
  MpuSettings with_mag;
  with_mag.magnetometer = true;
  const auto specs = one_sensor_per_bus(4, MpuModel::mpu9150, with_mag);
  SensorArray a(*rig.bus, std::span(specs.data(), 4));
  for (auto* m : rig.mpus) m->magnetometer().set_field_ut({20.0, -5.0, 42.0});  // AK8975 axes
  a.bring_up(rig.array);
  ASSERT_EQ(a.running_mask(), 0b1111U);
  for (std::size_t i = 0; i < 4; ++i) ASSERT_TRUE(a.driver(i).has_magnetometer());
  std::array<MpuSample, 4> out{};
  std::array<MagSample, 4> mag{};
  int fresh = 0;
  for (int k = 0; k < 20; ++k) {
    rig.array.sleep_until(rig.array.now() + kCycleNs);
    ASSERT_EQ(a.read(out), 0b1111U);
    const std::uint32_t got = a.read_magnetometers(rig.array.now(), mag);
    if (!got) continue;
    ASSERT_EQ(got, 0b1111U) << "all four or none: one start, one read";
    ++fresh;
    for (std::size_t i = 0; i < 4; ++i) {
      EXPECT_EQ(mag[i].t_start_ns, mag[0].t_start_ns) << "one parallel read";
      // In the MPU's axes (y, x, -z of the AK8975), within one adjusted count.
      const auto scale = a.driver(i).magnetometer_scale();
      EXPECT_NEAR(mag[i].field[0], -5e-6, scale[0]);
      EXPECT_NEAR(mag[i].field[1], 20e-6, scale[1]);
      EXPECT_NEAR(mag[i].field[2], -42e-6, scale[2]);
    }
  }
  // 9 ms a measurement, cycles of 5 ms: every other cycle.
  EXPECT_GE(fresh, 9);
  EXPECT_LE(fresh, 11);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(a.counters(i).bad_transfer, 0U);
}

TEST(SensorArray, ASensorWithoutAMagnetometerIsNotAskedForOne) {
  RegisterRig rig(2, MpuModel::mpu6050);
  rig.bring_up();
  std::array<MagSample, 2> mag{};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(rig.array.read_magnetometers(rig.clock.now() + k * 10000000ULL, mag), 0U);
  EXPECT_EQ(rig.array.counters(0).bad_transfer, 0U);
}

TEST(SensorArray, RefusesSpecsItCannotRunAndReadsNothing) {
  sim::SimRegisterArray sims(2, MpuModel::mpu6050);
  auto specs = one_sensor_per_bus(2, MpuModel::mpu6050, MpuSettings{});
  std::array<MpuSample, SensorArray::kMaxSensors> out{};

  EXPECT_EQ(SensorArray(sims.bus(), std::span(specs.data(), 0)).error(), SensorArrayError::no_sensors);
  std::array<SensorSpec, SensorArray::kMaxSensors + 1> many{};
  for (std::size_t i = 0; i < many.size(); ++i) many[i].address = static_cast<std::uint8_t>(0x10 + i);
  EXPECT_EQ(SensorArray(sims.bus(), many).error(), SensorArrayError::too_many);

  specs[1].bus = 2;  // the simulated array has buses 0 and 1
  SensorArray bad_bus(sims.bus(), std::span(specs.data(), 2));
  EXPECT_EQ(bad_bus.error(), SensorArrayError::no_such_bus);
  EXPECT_EQ(bad_bus.size(), 0U);
  EXPECT_EQ(bad_bus.read(out), 0U);

  specs[1].bus = 0;  // the same bus and address twice
  EXPECT_EQ(SensorArray(sims.bus(), std::span(specs.data(), 2)).error(), SensorArrayError::duplicate);
}

}  // namespace
}  // namespace imufuse::drivers::test
