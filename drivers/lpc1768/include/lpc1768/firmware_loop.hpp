// The firmware's work without its hardware: four MPUs brought up by the
// shared engine, then at every tick one lockstep cycle, the magnetometers,
// in fused mode the on-chip fusion, and one sample frame to the host (and
// once a second the driver counters); between ticks the host's commands,
// each acknowledged. The board's main() runs it on the FIO port, the cycle
// counter and UART0; a host build runs it on the simulator and a pty.
// Portable: no heap, no exceptions.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "imufuse/drivers/sensor_array.hpp"
#include "imufuse/drivers/uart_frame.hpp"
#include "lpc1768/byte_link.hpp"
#include "lpc1768/onchip_fusion.hpp"

namespace lpc1768 {

class FirmwareLoop {
 public:
  static constexpr std::size_t kSensors = 4;

  FirmwareLoop(imufuse::drivers::ParallelBus& bus, ByteLink& link, std::uint32_t rate_hz);

  // (Re)builds the array for the current rate and brings it up.
  template <class Clock>
  void bring_up(Clock& clock) {
    build();
    array_->bring_up(clock);
  }

  // One sampling tick at `now_ns` (the engine's clock), stamped `t_us`.
  void tick(std::uint64_t now_ns, std::uint32_t t_us);

  // What a command asks of the caller beyond its ack.
  enum class Action : std::uint8_t { none, rate_changed };
  // Reads the bytes waiting and answers every command in them.
  Action poll();

  std::uint32_t rate_hz() const { return rate_hz_; }
  std::uint8_t mode() const { return mode_; }  // uart::kModeRaw | kModeFused
  const OnchipFusion& fusion() const { return fusion_; }
  std::uint16_t seq() const { return seq_; }
  const imufuse::drivers::SensorArray& array() const { return *array_; }
  std::uint64_t frames_sent() const { return sent_; }
  std::uint64_t frames_dropped() const { return dropped_; }  // the link was full
  const imufuse::drivers::uart::FrameReader& reader() const { return reader_; }

 private:
  void build();
  void answer(const imufuse::drivers::uart::Command& c, Action& action);
  void send(std::span<const std::uint8_t> frame);

  imufuse::drivers::ParallelBus& bus_;
  ByteLink& link_;
  std::uint32_t rate_hz_;
  std::uint8_t mode_ = imufuse::drivers::uart::kModeRaw;
  imufuse::drivers::MpuSettings settings_{};
  // The bandwidths the fusion runs at, kept while it is off.
  float gyro_bw_ = 10, accel_bw_ = 10;
  OnchipFusion fusion_;
  std::optional<imufuse::drivers::SensorArray> array_;
  std::array<imufuse::drivers::MpuSample, kSensors> samples_{};
  std::array<imufuse::drivers::MagSample, kSensors> mags_{};
  imufuse::drivers::uart::FrameReader reader_;
  std::uint16_t seq_ = 0;
  std::uint32_t ticks_to_counters_ = 0;
  std::uint64_t sent_ = 0, dropped_ = 0;
};

}  // namespace lpc1768
