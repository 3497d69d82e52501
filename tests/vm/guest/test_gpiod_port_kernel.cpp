// The libgpiod line port (drivers/src/gpiod_line_port.cpp) on the kernel's GPIO
// character device, with gpio-sim as the chip: the lines are requested the way
// the daemon requests them, on the board's layout from etc/imufused.conf, and
// every level the port sets or reads is checked against the simulator's own
// view of the line.
#include <time.h>

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "gpio_sim_chip.hpp"
#include "imufuse/drivers/gpiod_line_port.hpp"

namespace imufuse::vmtest {
namespace {

namespace drv = imufuse::drivers;

std::uint64_t monotonic_now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

// The template's commented `int = [...]` example, for the data-ready lines.
const std::vector<unsigned> kTemplateIntLines = {24, 25, 12, 16};

class GpiodPort : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto cfg = config::load_config_file("/imufuse/etc/imufused.conf");
    scl_ = cfg.gpio.scl;
    sda_ = cfg.gpio.sda;
    ASSERT_EQ(sda_.size(), 4U) << "the template describes the four-bus board";
    ASSERT_EQ(scl_.size(), 4U);
    port_config_.chip = chip_.chip_name();
    port_config_.scl = scl_;
    port_config_.sda = sda_;
    port_config_.pull_up = cfg.gpio.bias_pull_up;
    port_config_.consumer = "imufuse-vm-test";
  }

  GpioSimChip chip_{"gpiodport", 32};
  std::vector<unsigned> scl_, sda_;
  drv::GpiodPortConfig port_config_;
};

TEST_F(GpiodPort, OpenDrainBulkRequestStartsReleasedWithPullUp) {
  drv::GpiodLinePort port;
  const auto r = port.open(port_config_);
  ASSERT_TRUE(r) << r.message;
  EXPECT_EQ(port.bus_count(), 4U);
  EXPECT_FALSE(port.shared_scl());
  for (unsigned line : scl_) {
    EXPECT_TRUE(chip_.pulled_up(line)) << "line " << line << ": bias_pull_up reached the chip";
    EXPECT_EQ(chip_.value(line), 1) << "line " << line << " released (idle bus)";
  }
  for (unsigned line : sda_) {
    EXPECT_TRUE(chip_.pulled_up(line)) << "line " << line;
    EXPECT_EQ(chip_.value(line), 1) << "line " << line;
  }
}

TEST_F(GpiodPort, BulkSetMovesExactlyTheRequestedLines) {
  drv::GpiodLinePort port;
  ASSERT_TRUE(port.open(port_config_));
  // Bus b's SDA low for odd b, SCL low for even b: every line gets its own level.
  ASSERT_TRUE(port.set_sda(0b0101));
  ASSERT_TRUE(port.set_scl(0b1010));
  for (unsigned b = 0; b < 4; ++b) {
    const int want_sda = (0b0101 >> b) & 1;
    const int want_scl = (0b1010 >> b) & 1;
    EXPECT_EQ(chip_.value(sda_[b]), want_sda) << "sda bus " << b;
    EXPECT_EQ(chip_.value(scl_[b]), want_scl) << "scl bus " << b;
  }
  // A released open-drain line follows its pull: the simulator's pull-down
  // stands for a device holding the line low, and drives nothing when the
  // port drives the line low itself.
  chip_.set_pull(sda_[0], false);
  EXPECT_EQ(chip_.value(sda_[0]), 0) << "released line pulled down by the 'device'";
  ASSERT_TRUE(port.set_sda(0));
  ASSERT_TRUE(port.set_scl(0));
  for (unsigned b = 0; b < 4; ++b) {
    EXPECT_EQ(chip_.value(sda_[b]), 0);
    EXPECT_EQ(chip_.value(scl_[b]), 0);
  }
  ASSERT_TRUE(port.set_sda(0b1111));
  ASSERT_TRUE(port.set_scl(0b1111));
  EXPECT_EQ(chip_.value(sda_[0]), 0) << "still held by the device";
  chip_.set_pull(sda_[0], true);
  for (unsigned b = 0; b < 4; ++b) EXPECT_EQ(chip_.value(sda_[b]), 1) << "bus " << b;
  EXPECT_EQ(port.calls(), 6U) << "one call per bulk operation";
}

TEST_F(GpiodPort, BulkGetSamplesEveryLineAsTheChipSeesIt) {
  drv::GpiodLinePort port;
  ASSERT_TRUE(port.open(port_config_));
  drv::LineLevels seen{};
  ASSERT_TRUE(port.sample(seen));
  EXPECT_EQ(seen.scl, 0b1111U);
  EXPECT_EQ(seen.sda, 0b1111U);
  // Devices hold SDA of buses 1 and 3 and SCL of bus 2 (clock stretching).
  chip_.set_pull(sda_[1], false);
  chip_.set_pull(sda_[3], false);
  chip_.set_pull(scl_[2], false);
  ASSERT_TRUE(port.sample(seen));
  EXPECT_EQ(seen.sda, 0b0101U);
  EXPECT_EQ(seen.scl, 0b1011U);
  // What the port drives low reads low whatever the pull.
  ASSERT_TRUE(port.set_sda(0b1110));
  ASSERT_TRUE(port.sample(seen));
  EXPECT_EQ(seen.sda, 0b0100U);
  EXPECT_EQ(port.calls(), 4U) << "one call per bulk operation";
}

TEST_F(GpiodPort, DataReadyEdgesCarryMonotonicKernelTimestamps) {
  port_config_.data_ready = kTemplateIntLines;
  for (unsigned line : kTemplateIntLines) chip_.set_pull(line, false);  // INT idles low
  drv::GpiodLinePort port;
  const auto r = port.open(port_config_);
  ASSERT_TRUE(r) << r.message;
  ASSERT_EQ(port.data_ready_count(), 4U);

  std::array<std::uint64_t, 4> stamps{};
  EXPECT_EQ(port.wait_data_ready(20'000'000, stamps), 0) << "no edge yet: a timeout";

  for (int round = 0; round < 3; ++round) {
    const unsigned which = 1U + static_cast<unsigned>(round);  // lines 1, 2, 3 in turn
    const std::uint64_t before = monotonic_now_ns();
    chip_.set_pull(kTemplateIntLines[which], true);  // rising edge
    int mask = 0;
    for (int tries = 0; tries < 50 && !(mask & (1 << which)); ++tries) {
      stamps.fill(0);
      const int got = port.wait_data_ready(100'000'000, stamps);
      ASSERT_GE(got, 0) << "wait_data_ready error " << -got;
      mask |= got;
    }
    const std::uint64_t after = monotonic_now_ns();
    ASSERT_EQ(mask, 1 << which) << "round " << round;
    EXPECT_GE(stamps[which], before) << "the edge is stamped on CLOCK_MONOTONIC after the write";
    EXPECT_LE(stamps[which], after) << "and before it was read";
    // The falling edge is consumed but not reported: INT is active high.
    chip_.set_pull(kTemplateIntLines[which], false);
    EXPECT_EQ(port.wait_data_ready(50'000'000, stamps), 0) << "a falling edge is no data-ready";
  }
  // Two lines at once are reported in one mask.
  chip_.set_pull(kTemplateIntLines[0], true);
  chip_.set_pull(kTemplateIntLines[3], true);
  int mask = 0;
  for (int tries = 0; tries < 50 && mask != 0b1001; ++tries) {
    const int got = port.wait_data_ready(100'000'000, stamps);
    ASSERT_GE(got, 0);
    mask |= got;
  }
  EXPECT_EQ(mask, 0b1001);
}

TEST_F(GpiodPort, MissingChipIsNamed) {
  port_config_.chip = "gpiochip97";
  drv::GpiodLinePort port;
  const auto r = port.open(port_config_);
  EXPECT_EQ(r.error, drv::GpiodError::chip_not_found);
  EXPECT_NE(r.message.find("gpiochip97"), std::string::npos) << r.message;
}

TEST_F(GpiodPort, LineOutOfRangeIsNamed) {
  port_config_.sda[2] = 40;  // the chip has 32 lines
  drv::GpiodLinePort port;
  const auto r = port.open(port_config_);
  EXPECT_EQ(r.error, drv::GpiodError::invalid_line);
  EXPECT_NE(r.message.find("line 40"), std::string::npos) << r.message;
}

TEST_F(GpiodPort, LineHeldByAnotherConsumerNamesIt) {
  drv::GpiodPortConfig other = port_config_;
  other.scl = {scl_[1]};
  other.sda = {30};
  other.consumer = "other-driver";
  drv::GpiodLinePort holder;
  ASSERT_TRUE(holder.open(other));
  drv::GpiodLinePort port;
  const auto r = port.open(port_config_);
  EXPECT_EQ(r.error, drv::GpiodError::line_busy);
  EXPECT_NE(r.message.find("line " + std::to_string(scl_[1])), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("other-driver"), std::string::npos) << r.message;
  holder.close();
  const auto again = port.open(port_config_);
  EXPECT_TRUE(again) << "free once the other consumer let go: " << again.message;
}

}  // namespace
}  // namespace imufuse::vmtest
