// The daemon's hardware-backed acquisition source (daemon/imufused/driver_source)
// on sim-wire: the real bit-bang engine and MPU driver over simulated wires,
// with the virtual clock kept in step with CLOCK_MONOTONIC.
#include "driver_source.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

#include "alloc_counter.hpp"
#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/mpu_driver.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"
#include "imufuse/drivers/sim/sim_wire_port.hpp"

namespace imufuse::daemon {
namespace {

namespace drv = imufuse::drivers;
constexpr double kG = 9.80665;
constexpr double kPi = 3.14159265358979323846;

config::DaemonConfig wire_config(int n = 4, const std::string& model = "mpu9150") {
  config::DaemonConfig c;
  c.backend = config::Backend::SimWire;
  c.rate_hz = 200;
  for (int i = 0; i < n; ++i) {
    config::SensorConfig s;
    s.bus = i;
    s.model = model;
    c.sensors.push_back(s);
  }
  return c;
}

std::string start_error(DriverSource& src) {
  try {
    src.start();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

struct Cycle {
  fusion::ArraySample sample;
  std::int64_t start_ns = 0, end_ns = 0;
  bool ok = false;
};

Cycle read_once(AcquisitionSource& src) {
  Cycle c;
  c.ok = src.read(c.sample, c.start_ns, c.end_ns);
  return c;
}

bool valid(const Cycle& c, int i) { return c.sample.sensor[static_cast<std::size_t>(i)].valid == fusion::kAllChannels; }

// Reads at about the configured rate until `done` holds or `limit_ms` passes.
template <class Done>
bool read_until(AcquisitionSource& src, Done&& done, int limit_ms = 3000) {
  const std::uint64_t end = drv::monotonic_ns() + static_cast<std::uint64_t>(limit_ms) * 1000000ULL;
  while (drv::monotonic_ns() < end) {
    const Cycle c = read_once(src);
    if (done(c)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

TEST(DriverSource, StartsFourSensorsAndReadsStaticValuesInSi) {
  DriverSource src(wire_config());
  const std::uint64_t t0 = drv::monotonic_ns();
  ASSERT_NO_THROW(src.start());
  // Bring-up waits the 100 ms after H_RESET in real time.
  EXPECT_GE(drv::monotonic_ns() - t0, 100000000ULL);
  EXPECT_STREQ(src.name(), "sim-wire");
  ASSERT_EQ(src.sensors().size(), 4U);

  for (int k = 0; k < 20; ++k) {
    const std::uint64_t before = drv::monotonic_ns();
    const Cycle c = read_once(src);
    const std::uint64_t after = drv::monotonic_ns();
    ASSERT_TRUE(c.ok);
    EXPECT_EQ(c.sample.n_sensors, 4);
    // CLOCK_MONOTONIC stamps of the burst, never in the future: the read
    // lasts as long as its bus time (17 bytes x 9 bits x 2.5 us and a bit).
    EXPECT_GE(c.start_ns, static_cast<std::int64_t>(before));
    EXPECT_LE(c.end_ns, static_cast<std::int64_t>(after));
    EXPECT_GE(c.end_ns - c.start_ns, 382500);
    EXPECT_LT(c.end_ns - c.start_ns, 400000);
    EXPECT_GE(static_cast<std::int64_t>(after - before), c.end_ns - c.start_ns);
    EXPECT_EQ(c.sample.t_ns, c.start_ns);
    EXPECT_EQ(src.last_skew_ns(), 0U);  // lockstep: every sensor sampled on the same edges
    const double accel_lsb = kG / 8192, gyro_lsb = kPi / 180 / 16.4;
    for (int i = 0; i < 4; ++i) {
      const auto& s = c.sample.sensor[static_cast<std::size_t>(i)];
      ASSERT_TRUE(valid(c, i)) << "sensor " << i;
      ASSERT_TRUE(s.temp_valid);
      // The still simulated part: +1 g on z, 25 degC, -4..3 LSB of noise.
      EXPECT_NEAR(s.accel[2], kG, 4.5 * accel_lsb);
      EXPECT_NEAR(s.accel[0], 0, 4.5 * accel_lsb);
      EXPECT_NEAR(s.accel[1], 0, 4.5 * accel_lsb);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(s.gyro[static_cast<std::size_t>(a)], 0, 4.5 * gyro_lsb);
      EXPECT_NEAR(s.temp, 25.0, 5.0 / 340);
      const auto* ms = src.last_sample(i);
      ASSERT_NE(ms, nullptr);
      EXPECT_EQ(static_cast<std::int64_t>(ms->t_start_ns), c.start_ns);
      EXPECT_EQ(static_cast<std::int64_t>(ms->t_end_ns), c.end_ns);
    }
  }
  for (int i = 0; i < 4; ++i) {
    const drv::MpuCounters k = src.counters(i);
    EXPECT_EQ(k.bad_transfer, 0U);
    EXPECT_EQ(k.reset, 0U);
  }
}

TEST(DriverSource, SensorInfoHasExactDatasheetScalesAndIioTemperature) {
  auto cfg = wire_config(2);
  cfg.sensors[1].model = "mpu9250";
  cfg.sensors[1].gyro_range_dps = 500;
  cfg.sensors[1].accel_range_g = 16;
  DriverSource src(cfg);
  ASSERT_NO_THROW(src.start());
  const auto& info = src.sensors();
  ASSERT_EQ(info.size(), 2U);
  EXPECT_EQ(info[0].model, "mpu9150");
  EXPECT_EQ(info[0].bus, "sim-wire0");
  EXPECT_EQ(info[0].address, 0x68U);
  EXPECT_DOUBLE_EQ(info[0].gyro_scale, kPi / 180 / 16.4);
  EXPECT_DOUBLE_EQ(info[0].accel_scale, kG / 8192);
  EXPECT_DOUBLE_EQ(info[0].temp_scale, 1 / 340.0);
  EXPECT_DOUBLE_EQ(info[0].temp_offset, 36.53 * 340);
  EXPECT_EQ(info[1].model, "mpu9250");
  EXPECT_EQ(info[1].bus, "sim-wire1");
  EXPECT_DOUBLE_EQ(info[1].gyro_scale, kPi / 180 / 65.5);
  EXPECT_DOUBLE_EQ(info[1].accel_scale, kG / 2048);
  EXPECT_DOUBLE_EQ(info[1].temp_scale, 1 / 333.87);
  EXPECT_NEAR(info[1].temp_offset, 21 * 333.87, 1e-9);
  // The IIO convention reproduces the driver's degC from a raw value.
  const Cycle c = read_once(src);
  ASSERT_TRUE(c.ok);
  for (int i = 0; i < 2; ++i) {
    const auto* ms = src.last_sample(i);
    ASSERT_NE(ms, nullptr);
    EXPECT_NEAR((ms->raw.temp + info[static_cast<std::size_t>(i)].temp_offset) * info[static_cast<std::size_t>(i)].temp_scale,
                c.sample.sensor[static_cast<std::size_t>(i)].temp, 1e-9);
    EXPECT_NEAR(ms->raw.accel[2] * info[static_cast<std::size_t>(i)].accel_scale, c.sample.sensor[static_cast<std::size_t>(i)].accel[2],
                1e-12);
  }
  // The configuration table the driver verified.
  const auto* d = src.driver(1);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->model(), drv::MpuModel::mpu9250);
  EXPECT_DOUBLE_EQ(d->config().sample_rate_hz(), 200.0);
}

TEST(DriverSource, SampleRateDividerNeverSlowerThanTheLoop) {
  for (const double rate : {1000.0, 333.0, 300.0, 200.0, 150.0, 7.0}) {
    auto cfg = wire_config(1);
    cfg.rate_hz = rate;
    DriverSource src(cfg);
    ASSERT_NO_THROW(src.start()) << rate;
    const double got = src.driver(0)->config().sample_rate_hz();
    EXPECT_GE(got, rate);
    EXPECT_LT(got, rate * 1.6 + 1) << rate;
  }
}

TEST(DriverSource, NackingSensorIsInvalidAndCountedOthersUntouched) {
  DriverSource src(wire_config());
  ASSERT_NO_THROW(src.start());
  src.sim_mpu(1)->faults().nack = true;
  for (int k = 0; k < 5; ++k) {
    const Cycle c = read_once(src);
    ASSERT_TRUE(c.ok);
    EXPECT_EQ(c.sample.sensor[1].valid, 0);
    EXPECT_FALSE(c.sample.sensor[1].temp_valid);
    for (int i : {0, 2, 3}) EXPECT_TRUE(valid(c, i)) << i;
    EXPECT_EQ(src.last_sample(1)->status, drv::BusStatus::nack);
  }
  EXPECT_GE(src.counters(1).nack, 5U);
  EXPECT_GE(src.counters(1).bad_transfer, src.counters(1).nack);
  for (int i : {0, 2, 3}) EXPECT_EQ(src.counters(i).bad_transfer, 0U) << i;
  src.sim_mpu(1)->faults().nack = false;
  const Cycle c = read_once(src);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(valid(c, i)) << i;
}

TEST(DriverSource, SlaveHoldingSdaLowIsRecoveredWithoutDisturbingOthers) {
  DriverSource src(wire_config());
  ASSERT_NO_THROW(src.start());
  src.sim_port()->slave(2)->hold_sda_low(5);
  const Cycle c = read_once(src);
  EXPECT_EQ(c.sample.sensor[2].valid, 0);
  EXPECT_EQ(src.last_sample(2)->status, drv::BusStatus::busy);  // found low at START
  for (int i : {0, 1, 3}) EXPECT_TRUE(valid(c, i)) << i;
  EXPECT_GE(src.counters(2).bad_transfer, 1U);
  EXPECT_EQ(src.counters(2).nack, 0U);
  // The nine-clock recovery after that transfer frees the bus for the next one.
  const Cycle next = read_once(src);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(valid(next, i)) << i;
  for (int i : {0, 1, 3}) EXPECT_EQ(src.counters(i).bad_transfer, 0U) << i;
}

TEST(DriverSource, SilentResetIsFoundAndReinitialisedWhileOthersRun) {
  DriverSource src(wire_config());
  ASSERT_NO_THROW(src.start());
  src.sim_mpu(3)->silent_reset();
  int others_invalid = 0, cycles = 0;
  bool went_invalid = false;
  const bool back = read_until(src, [&](const Cycle& c) {
    ++cycles;
    for (int i : {0, 1, 2}) others_invalid += !valid(c, i);
    if (!valid(c, 3)) went_invalid = true;
    return went_invalid && valid(c, 3);
  });
  EXPECT_TRUE(back) << "sensor 3 did not come back";
  EXPECT_TRUE(went_invalid);
  EXPECT_EQ(others_invalid, 0);
  const drv::MpuCounters k = src.counters(3);
  EXPECT_EQ(k.reset, 1U);
  EXPECT_GE(k.register_mismatch + k.stuck, 1U);
  for (int i : {0, 1, 2}) EXPECT_EQ(src.counters(i).reset, 0U) << i;
  EXPECT_TRUE(src.driver(3)->running());
  // Its configuration is back: the table reads back as written.
  EXPECT_EQ(src.sim_mpu(3)->peek(0x6B), 0x01);
}

TEST(DriverSource, ReadCycleDoesNotAllocate) {
  DriverSource src(wire_config());
  ASSERT_NO_THROW(src.start());
  fusion::ArraySample s;
  std::int64_t a = 0, b = 0;
  for (int k = 0; k < 3; ++k) src.read(s, a, b);
  // Including a fault and the re-initialisation steps that follow it.
  src.sim_mpu(0)->silent_reset();
  src.sim_mpu(2)->faults().nack = true;
  const std::uint64_t before = imufuse::test::allocation_count();
  int k = 0;
  bool went_invalid = false;
  const bool back = read_until(src, [&](const Cycle& c) {
    (void)src.counters(k++ % 4);
    went_invalid |= !valid(c, 0);
    return went_invalid && valid(c, 0);
  });
  EXPECT_EQ(imufuse::test::allocation_count(), before);
  EXPECT_TRUE(back);  // reset, 100 ms wait, identify, configure and verify: all inside read()
  EXPECT_GE(k, 5);  // the recovery spanned many cycles (fewer under a sanitizer: slower reads)
}

TEST(DriverSource, CountersAreReadableFromAnotherThread) {
  DriverSource src(wire_config());
  ASSERT_NO_THROW(src.start());
  src.sim_mpu(0)->faults().nack = true;
  std::atomic<bool> stop{false};
  std::uint64_t seen = 0;
  std::thread reader([&] {
    while (!stop.load()) seen = std::max(seen, src.counters(0).nack);
  });
  for (int k = 0; k < 20; ++k) read_once(src);
  stop.store(true);
  reader.join();
  EXPECT_GE(src.counters(0).nack, 20U);
  EXPECT_LE(seen, src.counters(0).nack);
}

TEST(DriverSource, InterruptMakesReadGiveUp) {
  DriverSource src(wire_config(1));
  ASSERT_NO_THROW(src.start());
  src.interrupt();
  const Cycle c = read_once(src);
  EXPECT_FALSE(c.ok);
  EXPECT_EQ(c.sample.sensor[0].valid, 0);
}

TEST(DriverSource, NothingAnsweringFailsWithOneLineNamingTheSensor) {
  SimWireOptions empty;
  empty.empty_buses = 0xF;
  DriverSource src(wire_config(), empty);
  const std::string e = start_error(src);
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_EQ(e.rfind("sensor[0] (bus 0 = sim-wire0, address 0x68): no answer (3 transfers NACKed)", 0), 0U) << e;
  EXPECT_NE(e.find("also sensor[1], sensor[2], sensor[3] (4 of 4 sensors failed)"), std::string::npos) << e;
}

TEST(DriverSource, OneMissingSensorIsNamed) {
  SimWireOptions opt;
  opt.empty_buses = 1U << 2;
  DriverSource src(wire_config(), opt);
  EXPECT_EQ(start_error(src), "sensor[2] (bus 2 = sim-wire2, address 0x68): no answer (3 transfers NACKed)");
}

TEST(DriverSource, WrongWhoAmIAndModelMismatchAreNamed) {
  {
    SimWireOptions opt;
    opt.before_bring_up = [](drv::sim::SimMpu& mpu, int sensor) {
      if (sensor == 1) mpu.faults().who_am_i = 0x12;
    };
    DriverSource src(wire_config(2), opt);
    EXPECT_EQ(start_error(src),
              "sensor[1] (bus 1 = sim-wire1, address 0x68): answers, but WHO_AM_I is 0x12, not an "
              "MPU-60x0/9150/6500/9250/9255");
  }
  {
    auto cfg = wire_config(2);
    cfg.sensors[1].model = "mpu6500";
    SimWireOptions opt;
    opt.before_bring_up = [](drv::sim::SimMpu& mpu, int sensor) {
      if (sensor == 1) mpu.faults().who_am_i = 0x71;
    };
    DriverSource src(cfg, opt);
    EXPECT_EQ(start_error(src),
              "sensor[1] (bus 1 = sim-wire1, address 0x68): WHO_AM_I 0x71 is an MPU-9250, but sensor[1].model is "
              "mpu6500 (or set it to auto)");
  }
  {
    // "auto" takes what WHO_AM_I says; the simulated part follows the config.
    auto cfg = wire_config(2);
    cfg.sensors[0].model = "auto";
    cfg.sensors[1].model = "mpu6500";
    DriverSource src(cfg);
    ASSERT_NO_THROW(src.start());
    EXPECT_EQ(src.sensors()[0].model, "mpu6050");
    EXPECT_EQ(src.sensors()[1].model, "mpu6500");
    EXPECT_DOUBLE_EQ(src.sensors()[1].temp_scale, 1 / 333.87);
  }
}

TEST(DriverSource, BusHeldBusyIsReportedAsSuch) {
  SimWireOptions opt;
  opt.before_bring_up = [](drv::sim::SimMpu& mpu, int sensor) {
    if (sensor == 0) mpu.faults().bus_busy = true;
  };
  DriverSource src(wire_config(2), opt);
  const std::string e = start_error(src);
  EXPECT_EQ(e.rfind("sensor[0] (bus 0 = sim-wire0, address 0x68): no answer (3 transfers failed, last busy: SCL or SDA "
                    "held low; pull-ups?)",
                    0),
            0U)
      << e;
}

TEST(DriverSource, TwoSensorsOnOneBusAtTwoAddresses) {
  auto cfg = wire_config(3);
  cfg.sensors[2].bus = 0;
  cfg.sensors[2].address = 0x69;
  DriverSource src(cfg);
  ASSERT_NO_THROW(src.start());
  for (int k = 0; k < 5; ++k) {
    const Cycle c = read_once(src);
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(valid(c, i)) << i;
    EXPECT_NEAR(c.sample.sensor[2].accel[2], kG, 0.01);
  }
  EXPECT_EQ(src.sensors()[2].address, 0x69U);
  EXPECT_EQ(src.sensors()[2].bus, "sim-wire0");
}

TEST(DriverSource, ConfigErrorsNameTheKey) {
  {
    // A config built in code goes through the config's own rules (their
    // cases are in Config.AcquisitionRules*).
    auto cfg = wire_config(2);
    cfg.sensors[1].bus = 0;
    DriverSource src(cfg);
    EXPECT_EQ(start_error(src), "(built-in defaults): sensor[1].bus: 0 with address 0x68 is also sensor[0]'s");
  }
  {
    auto cfg = wire_config(1);
    cfg.backend = config::Backend::I2cDev;
    cfg.i2c_buses = {"/dev/i2c-imufuse-missing"};
    DriverSource src(cfg);
    EXPECT_EQ(start_error(src),
              "acquisition.i2cdev.buses[0]: /dev/i2c-imufuse-missing not found (is i2c-dev loaded? modprobe i2c-dev)");
  }
  {
    auto cfg = wire_config(1);
    cfg.backend = config::Backend::I2cDev;
    cfg.i2c_buses = {"/dev/null"};
    DriverSource src(cfg);
    // /dev/null opens but answers no I2C_FUNCS: the adapter is named.
    const std::string e = start_error(src);
    EXPECT_EQ(e, "acquisition.i2cdev.buses[0]: /dev/null is not an I2C adapter (I2C_FUNCS: Inappropriate ioctl for device)");
  }
  {
    // An adapter another process holds (flock, as a second imufused would):
    // refused before a transfer, so the two never interleave. A plain file
    // stands in for the node: the claim comes before the I2C_FUNCS check.
    const std::string path = ::testing::TempDir() + "imufuse-claimed-adapter-" + std::to_string(::getpid());
    const int holder = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    ASSERT_GE(holder, 0);
    ASSERT_EQ(::flock(holder, LOCK_EX | LOCK_NB), 0);
    auto cfg = wire_config(1);
    cfg.backend = config::Backend::I2cDev;
    cfg.i2c_buses = {path};
    {
      DriverSource src(cfg);
      EXPECT_EQ(start_error(src), "acquisition.i2cdev.buses[0]: " + path +
                                      " is in use by another imufused (or another program holding a lock on it); "
                                      "two on one adapter would interleave their transfers");
    }
    ::close(holder);
    DriverSource src(cfg);
    EXPECT_NE(start_error(src).find("is not an I2C adapter"), std::string::npos) << "free again: the open goes on";
    ::unlink(path.c_str());
  }
  {
    auto cfg = wire_config(4);
    cfg.backend = config::Backend::Gpio;
    cfg.gpio.chip = "gpiochip-imufuse-missing";
    cfg.gpio.scl = {2};
    cfg.gpio.sda = {3, 4, 5, 6};
    DriverSource src(cfg);
    EXPECT_EQ(start_error(src), "acquisition.gpio.chip: GPIO chip gpiochip-imufuse-missing not found");
  }
  auto cfg = wire_config(1);
  cfg.backend = config::Backend::Sim;
  EXPECT_THROW(make_driver_source(cfg), std::invalid_argument);
}

TEST(DriverSource, ConfigFaultsRunOnTheWire) {
  auto cfg = wire_config(2);
  fusion::Fault dead;
  dead.sensor = 1;
  dead.kind = fusion::Fault::Kind::Dead;
  dead.t_s = 0.02;
  cfg.sim.faults.push_back(dead);
  DriverSource src(cfg);
  ASSERT_NO_THROW(src.start());
  EXPECT_TRUE(read_until(src, [](const Cycle& c) { return valid(c, 0) && !valid(c, 1); }, 500));
  EXPECT_GE(src.counters(1).nack, 1U);
}

}  // namespace
}  // namespace imufuse::daemon
