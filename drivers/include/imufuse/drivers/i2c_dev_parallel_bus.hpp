// Several /dev/i2c-N adapters read in parallel: one worker thread per bus,
// all released by one futex wake for each transaction, so the sensors'
// transfers start within the wake-up spread of the threads. That spread is
// measured on every transaction (skew of the start stamps) and kept.
// A transaction on a single bus runs in the caller's thread: no hand-off.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <span>
#include <thread>
#include <vector>

#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/parallel_bus.hpp"

namespace imufuse::drivers {

class I2cDevParallelBus final : public ParallelBus {
 public:
  explicit I2cDevParallelBus(std::span<I2cDevBus* const> buses);
  ~I2cDevParallelBus() override;
  I2cDevParallelBus(const I2cDevParallelBus&) = delete;
  I2cDevParallelBus& operator=(const I2cDevParallelBus&) = delete;

  std::size_t bus_count() const override { return count_; }
  void write_register(std::uint32_t mask, std::uint8_t address, std::uint8_t reg,
                      std::span<const std::uint8_t> values, std::span<Transfer> results) override;
  void read_registers(std::uint32_t mask, std::uint8_t address, std::uint8_t reg, std::size_t length,
                      std::span<std::uint8_t> out, std::span<Transfer> results) override;

  // The caller waits for these threads on every transaction, so they must be
  // scheduled like the caller: a worker left at normal priority would queue
  // behind whatever the caller outranks (priority inversion). Gives every
  // worker `policy` at `priority` (the caller passes its own); returns 0, or
  // the first error number, in which case the workers before the failing one
  // have the new scheduling and the rest the old. CPU affinity is left alone:
  // the workers run the buses side by side.
  int set_worker_scheduling(int policy, int priority);

  std::uint64_t last_skew_ns() const { return last_skew_ns_; }
  std::uint64_t max_skew_ns() const { return max_skew_ns_; }

 private:
  struct Job {
    bool read = false;
    std::uint32_t mask = 0;
    std::uint8_t address = 0, reg = 0;
    std::size_t length = 0;
    const std::uint8_t* values = nullptr;
    std::uint8_t* out = nullptr;
    Transfer* results = nullptr;
  };

  void run(const Job& job);
  void run_one(const Job& job, std::size_t b);
  void worker(std::size_t b);

  std::array<I2cDevBus*, kMaxBuses> buses_{};
  std::size_t count_ = 0;
  Job job_{};
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> quit_{false};
  std::vector<std::thread> workers_;
  std::uint64_t last_skew_ns_ = 0;
  std::uint64_t max_skew_ns_ = 0;
};

}  // namespace imufuse::drivers
