#include "imufuse/drivers/i2c_dev_parallel_bus.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <bit>

namespace imufuse::drivers {

I2cDevParallelBus::I2cDevParallelBus(std::span<I2cDevBus* const> buses)
    : count_(std::min(buses.size(), kMaxBuses)) {
  std::copy_n(buses.begin(), count_, buses_.begin());
  workers_.reserve(count_);
  for (std::size_t b = 0; b < count_; ++b) workers_.emplace_back([this, b] { worker(b); });
}

I2cDevParallelBus::~I2cDevParallelBus() {
  quit_.store(true);
  generation_.fetch_add(1);
  generation_.notify_all();
  for (auto& w : workers_) w.join();
}

int I2cDevParallelBus::set_worker_scheduling(int policy, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  for (auto& w : workers_) {
    if (int e = pthread_setschedparam(w.native_handle(), policy, &sp)) return e;
  }
  return 0;
}

void I2cDevParallelBus::worker(std::size_t b) {
  std::uint64_t seen = 0;
  for (;;) {
    generation_.wait(seen);
    seen = generation_.load();
    if (quit_.load()) return;
    // Every worker checks in, in the mask or not, so job_ is never rewritten
    // while a late waker still reads it.
    if (job_.mask >> b & 1U) run_one(job_, b);
    if (pending_.fetch_sub(1) == 1) pending_.notify_one();
  }
}

void I2cDevParallelBus::run_one(const Job& job, std::size_t b) {
  I2cDevBus& bus = *buses_[b];
  if (job.read) {
    job.results[b] = bus.read_registers(job.address, job.reg, std::span(job.out + b * job.length, job.length));
  } else {
    job.results[b] = bus.write_register(job.address, job.reg, job.values[b]);
  }
}

void I2cDevParallelBus::run(const Job& job) {
  for (std::size_t b = 0; b < count_; ++b) {
    if (!(job.mask >> b & 1U)) job.results[b] = Transfer{};
  }
  const int n = std::popcount(job.mask);
  if (n == 1) {
    run_one(job, static_cast<std::size_t>(std::countr_zero(job.mask)));
  } else if (n > 1) {
    job_ = job;
    pending_.store(static_cast<int>(count_));
    generation_.fetch_add(1);  // release: every worker wakes on the same futex
    generation_.notify_all();
    for (int left = pending_.load(); left != 0; left = pending_.load()) pending_.wait(left);
  }
  last_skew_ns_ = start_skew_ns(std::span<const Transfer>(job.results, count_));
  max_skew_ns_ = std::max(max_skew_ns_, last_skew_ns_);
}

void I2cDevParallelBus::write_register(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                                       std::span<const std::uint8_t> values, std::span<Transfer> results) {
  Job job;
  job.mask = mask & ((1U << count_) - 1U);
  job.address = address;
  job.reg = reg;
  job.values = values.data();
  job.results = results.data();
  run(job);
}

void I2cDevParallelBus::read_registers(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                                       std::size_t length, std::span<std::uint8_t> out,
                                       std::span<Transfer> results) {
  Job job;
  job.read = true;
  job.mask = mask & ((1U << count_) - 1U);
  job.address = address;
  job.reg = reg;
  job.length = length;
  job.out = out.data();
  job.results = results.data();
  run(job);
}

}  // namespace imufuse::drivers
