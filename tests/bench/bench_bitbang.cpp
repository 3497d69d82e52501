// The lockstep bit-bang figures of SPEC §8 on the wire-level simulator:
//   skew between the sensors' samples (bit-times),
//   port calls per I2C bit, 4 buses against 1,
//   virtual duration of one sample read at 400 kHz against the wire minimum,
//   CPU time per sample read (the engine plus the simulated wires);
// and, for comparison, the thread-release skew of the /dev/i2c-N backend.
// Virtual time makes every figure but the CPU time exact and repeatable.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <memory>
#include <vector>

#include "../drivers/fake_i2c_kernel.hpp"
#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"

#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "imufuse/drivers/sim/sim_arrays.hpp"

namespace {

namespace drv = imufuse::drivers;

constexpr std::size_t kSampleBytes = drv::mpu::kSampleBytes;
// Bytes on the wire per sample read and bus: address+W, register, address+R, 14 data.
constexpr double kBytesPerRead = 3 + kSampleBytes;

struct Figures {
  double calls_per_bit = 0;
  double virtual_us = 0;
  double minimum_us = 0;
  double skew_bits = 0;
  double achieved_khz = 0;
};

// One 14-byte burst from ACCEL_XOUT_H on every bus, measured on a fresh array.
Figures measure(std::size_t buses, std::uint32_t hz) {
  drv::sim::SimWireArray sim(buses, drv::MpuModel::mpu9150, false, drv::BitBangTiming::for_rate(hz));
  std::array<std::uint8_t, drv::kMaxBuses * kSampleBytes> out{};
  std::array<drv::Transfer, drv::kMaxBuses> results{};
  const std::uint64_t calls0 = sim.port().calls();
  sim.bus().read_registers(sim.all(), drv::mpu::kAddress, drv::mpu::reg::ACCEL_XOUT_H, kSampleBytes, out, results);
  Figures f;
  const auto& st = sim.bus().stats();
  const double bit_ns = 1e9 / hz;
  f.calls_per_bit = static_cast<double>(sim.port().calls() - calls0) / static_cast<double>(st.bits);
  f.virtual_us = static_cast<double>(results[0].t_end_ns - results[0].t_start_ns) / 1e3;
  f.minimum_us = kBytesPerRead * 9 * bit_ns / 1e3;
  f.skew_bits = static_cast<double>(drv::start_skew_ns(std::span(results.data(), buses))) / bit_ns;
  f.achieved_khz = st.achieved_hz() / 1e3;
  return f;
}

void report(benchmark::State& state, std::size_t buses, std::uint32_t hz) {
  const Figures f = measure(buses, hz);
  const Figures one = measure(1, hz);
  state.counters["buses"] = static_cast<double>(buses);
  state.counters["calls_per_bit"] = f.calls_per_bit;
  state.counters["calls_vs_1bus"] = f.calls_per_bit / one.calls_per_bit;
  state.counters["virtual_us"] = f.virtual_us;
  state.counters["minimum_us"] = f.minimum_us;
  state.counters["over_minimum_pct"] = 100.0 * (f.virtual_us / f.minimum_us - 1.0);
  state.counters["skew_bits"] = f.skew_bits;
  state.counters["achieved_khz"] = f.achieved_khz;
}

// CPU per sample read: the engine's 14-byte burst on N simulated buses.
void BM_SampleBurst(benchmark::State& state) {
  const auto buses = static_cast<std::size_t>(state.range(0));
  const auto hz = static_cast<std::uint32_t>(state.range(1));
  drv::sim::SimWireArray sim(buses, drv::MpuModel::mpu9150, false, drv::BitBangTiming::for_rate(hz));
  std::array<std::uint8_t, drv::kMaxBuses * kSampleBytes> out{};
  std::array<drv::Transfer, drv::kMaxBuses> results{};
  for (auto _ : state) {
    sim.bus().read_registers(sim.all(), drv::mpu::kAddress, drv::mpu::reg::ACCEL_XOUT_H, kSampleBytes, out, results);
    benchmark::DoNotOptimize(out.data());
  }
  report(state, buses, hz);
}
BENCHMARK(BM_SampleBurst)->Args({1, 400000})->Args({4, 400000})->Args({4, 100000})->Unit(benchmark::kMicrosecond);

// CPU per full driver read cycle: the lockstep burst, decode to SI, and the
// one-entry configuration re-check, for four sensors brought up by the driver.
void BM_LockstepReadCycle(benchmark::State& state) {
  const auto buses = static_cast<std::size_t>(state.range(0));
  drv::sim::SimWireArray sim(buses, drv::MpuModel::mpu9150, false, drv::BitBangTiming::for_rate(400000));
  const auto specs = drv::one_sensor_per_bus(buses, drv::MpuModel::mpu9150, drv::MpuSettings{});
  drv::SensorArray sensors(sim.bus(), std::span(specs.data(), buses));
  sensors.bring_up(sim);
  if (sensors.running_mask() != sim.all()) {
    state.SkipWithError("bring-up failed");
    return;
  }
  std::array<drv::MpuSample, drv::kMaxBuses> out{};
  std::uint64_t valid = 0, skew = 0;
  for (auto _ : state) {
    valid += static_cast<std::uint64_t>(__builtin_popcount(sensors.read(out)));
    skew = std::max(skew, sensors.last_skew_ns());
    // Keep virtual time moving like a 200 Hz loop, so the data changes.
    sim.sleep_until(sim.port().now_ns() + 5000000);
  }
  state.counters["valid_per_cycle"] = static_cast<double>(valid) / static_cast<double>(state.iterations());
  state.counters["max_skew_ns"] = static_cast<double>(skew);
}
BENCHMARK(BM_LockstepReadCycle)->Arg(1)->Arg(4)->Unit(benchmark::kMicrosecond);

// /dev/i2c-N in parallel, on the ioctl-level fake kernel: what is measured
// is the release spread of the four worker threads (no real bus time).
void BM_I2cDevParallelSkew(benchmark::State& state) {
  imufuse::drivers::test::FakeI2cKernel kernel(4);
  const drv::I2cSyscalls sys = kernel.syscalls();
  std::vector<std::unique_ptr<drv::sim::SimMpu>> mpus;
  std::vector<std::unique_ptr<drv::I2cDevBus>> buses;
  std::vector<drv::I2cDevBus*> ptrs;
  for (std::size_t b = 0; b < 4; ++b) {
    mpus.push_back(std::make_unique<drv::sim::SimMpu>(drv::MpuModel::mpu9250, 0x68, static_cast<std::uint32_t>(b + 1)));
    kernel.adapter(b).path = "/dev/i2c-" + std::to_string(b + 1);
    kernel.adapter(b).device = mpus.back().get();
    buses.push_back(std::make_unique<drv::I2cDevBus>(sys));
    if (buses.back()->open(kernel.adapter(b).path) != 0) {
      state.SkipWithError("fake adapter did not open");
      return;
    }
    ptrs.push_back(buses.back().get());
  }
  drv::I2cDevParallelBus parallel(ptrs);
  std::array<std::uint8_t, 4 * kSampleBytes> out{};
  std::array<drv::Transfer, 4> results{};
  std::vector<std::uint64_t> skews;
  for (auto _ : state) {
    parallel.read_registers(0xF, drv::mpu::kAddress, drv::mpu::reg::ACCEL_XOUT_H, kSampleBytes, out, results);
    skews.push_back(parallel.last_skew_ns());
  }
  std::sort(skews.begin(), skews.end());
  state.counters["skew_p50_us"] = static_cast<double>(skews[skews.size() / 2]) / 1e3;
  state.counters["skew_p99_us"] = static_cast<double>(skews[skews.size() * 99 / 100]) / 1e3;
  state.counters["skew_max_us"] = static_cast<double>(skews.back()) / 1e3;
}
BENCHMARK(BM_I2cDevParallelSkew)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
