// `imufuse probe` end to end: the sim-wire trace decoded by sigrok-cli's i2c
// decoder on every bus, and the one-line errors of the command.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "probe_run.hpp"

namespace {

using namespace imufuse::test;

// Annotations of one decoder instance ("i2c-1: Data read: 3B" -> "Data read: 3B").
std::map<std::string, std::vector<std::string>> by_decoder(const std::string& text) {
  std::map<std::string, std::vector<std::string>> m;
  for (const auto& l : lines(text)) {
    const auto colon = l.find(": ");
    if (colon != std::string::npos) m[l.substr(0, colon)].push_back(l.substr(colon + 2));
  }
  return m;
}

// Every sample read in a decoded stream: START, 0x68+W, 0x3B, Sr, 0x68+R,
// 14 bytes ACKed but the last, which is NACKed, STOP.
int count_sample_reads(const std::vector<std::string>& a, std::string* why) {
  int reads = 0;
  for (std::size_t i = 0; i + 8 < a.size(); ++i) {
    if (a[i] != "Start" || a[i + 1] != "Write" || a[i + 2] != "Address write: 68" || a[i + 3] != "ACK" ||
        a[i + 4] != "Data write: 3B") {
      continue;
    }
    std::size_t j = i + 5;
    const std::vector<std::string> head = {"ACK", "Start repeat", "Read", "Address read: 68", "ACK"};
    for (const auto& h : head) {
      if (j >= a.size() || a[j] != h) {
        *why = "expected '" + h + "' at annotation " + std::to_string(j);
        return -1;
      }
      ++j;
    }
    for (int byte = 0; byte < 14; ++byte, j += 2) {
      if (j + 1 >= a.size() || a[j].rfind("Data read: ", 0) != 0) {
        *why = "expected data byte " + std::to_string(byte) + " at annotation " + std::to_string(j);
        return -1;
      }
      const std::string ack = byte == 13 ? "NACK" : "ACK";
      if (a[j + 1] != ack) {
        *why = "byte " + std::to_string(byte) + " followed by '" + a[j + 1] + "', expected " + ack;
        return -1;
      }
    }
    if (j >= a.size() || a[j] != "Stop") {
      *why = "no STOP after the 14 bytes";
      return -1;
    }
    ++reads;
    i = j;
  }
  return reads;
}

TEST(ProbeSigrok, SimWireTraceDecodesAsFourLockstepSampleReads) {
  // Not finding the decoder is a failure, never a skip: the check is the point.
  ASSERT_EQ(std::system("command -v sigrok-cli >/dev/null 2>&1"), 0)
      << "sigrok-cli is not installed (packaging/install-deps.sh installs it)";
  const ScratchFile trace("probe_trace", ".vcd");
  const std::string& vcd = trace.path();
  const Ran p = run(probe("--backend sim-wire --samples 5 --trace-vcd " + vcd));
  ASSERT_EQ(p.status, 0) << p.err;
  // compress shortens the idle stretches (the 100 ms reset wait, the 5 ms
  // sample period) so the decoder does not walk 10^8 idle samples.
  std::string cmd = "sigrok-cli -I vcd:compress=20000 -i " + vcd;
  for (int b = 0; b < 4; ++b) {
    cmd += " -P i2c:scl=scl" + std::to_string(b) + ":sda=sda" + std::to_string(b);
  }
  const Ran d = run(cmd + " -A i2c=addr-data");
  ASSERT_EQ(d.status, 0) << d.err;
  const auto decoded = by_decoder(d.out);
  ASSERT_EQ(decoded.size(), 4U) << d.out.substr(0, 2000);
  for (const auto& [name, annotations] : decoded) {
    std::string why;
    EXPECT_EQ(count_sample_reads(annotations, &why), 5) << name << ": " << why;
    int nacks = 0, addresses = 0;
    for (const auto& a : annotations) {
      nacks += a == "NACK";
      if (a.rfind("Address ", 0) == 0) {
        ++addresses;
        EXPECT_TRUE(a == "Address write: 68" || a == "Address read: 68") << name << ": " << a;
      }
      EXPECT_EQ(a.find("Warning"), std::string::npos) << name << ": " << a;
    }
    // Every read ends with the master's NACK; nothing else is NACKed on a healthy bus.
    int reads = 0;
    for (const auto& a : annotations) reads += a == "Address read: 68";
    EXPECT_EQ(nacks, reads) << name;
    EXPECT_GT(addresses, 20) << name << ": bring-up traffic is missing";
  }
  // The four decoders saw the same transactions.
  EXPECT_EQ(decoded.at("i2c-1").size(), decoded.at("i2c-4").size());
}

TEST(ProbeCommand, HelpWorks) {
  const Ran r = run(probe("--help"));
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("usage: imufuse probe (--backend SPEC | --config FILE)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--trace-vcd"), std::string::npos);
}

TEST(ProbeCommand, RegisterLevelSimulatorReportsModelAndSamples) {
  const Ran r = run(probe("--backend sim --model mpu9250 --samples 3"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("bus 3 [sim bus 3]: MPU-9250, WHO_AM_I 0x71, address 0x68"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ACCEL_CONFIG2=0x03"), std::string::npos);
  EXPECT_NE(r.out.find("sample 2: skew"), std::string::npos);
}

TEST(ProbeCommand, MissingGpioChipIsOneClearLine) {
  const Ran r = run(probe("--backend gpio:gpiochip-imufuse-none:scl=2:sda=3,4,5,6"));
  EXPECT_EQ(r.status, 66);
  // The daemon's words, key included: probe opens the hardware the way it does.
  EXPECT_EQ(r.err, "imufuse probe: acquisition.gpio.chip: GPIO chip gpiochip-imufuse-none not found\n");
}

TEST(ProbeCommand, MissingI2cAdapterIsOneClearLine) {
  const Ran r = run(probe("--backend i2c:/dev/i2c-imufuse-none"));
  EXPECT_EQ(r.status, 66);
  EXPECT_EQ(r.err,
            "imufuse probe: acquisition.i2cdev.buses[0]: /dev/i2c-imufuse-none not found (is i2c-dev loaded? modprobe "
            "i2c-dev)\n");
}

TEST(ProbeCommand, SensorThatDoesNotAnswerIsNamedAndTheOthersStillRead) {
  const Ran r = run(probe("--backend sim-wire --samples 1 --sim-fault 2:nack"));
  EXPECT_EQ(r.status, 66);
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 2U) << r.err;
  EXPECT_EQ(err[0], "imufuse probe: bus 2 [sim-wire2]: no answer (3 transfers NACKed)");
  EXPECT_EQ(err[1], "imufuse probe: 1 of 4 sensors did not come up");
  EXPECT_NE(r.out.find("sample 0: skew 0 ns over 3 sensors"), std::string::npos) << r.out;
}

TEST(ProbeCommand, WrongWhoAmIIsNamed) {
  const Ran r = run(probe("--backend sim --samples 0 --sim-fault 1:whoami"));
  EXPECT_EQ(r.status, 66);
  EXPECT_NE(r.err.find("bus 1 [sim bus 1]: answers, but WHO_AM_I is 0x12"), std::string::npos) << r.err;
}

TEST(ProbeCommand, SilentResetIsReinitialisedWhileSampling) {
  const Ran r = run(probe("--backend sim-wire:2 --samples 20 --sim-fault 1:reset"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("bus 1: bad_transfer 0 nack 0 register_mismatch 1 reset 1"), std::string::npos) << r.out;
}

TEST(ProbeCommand, BadBackendIsAUsageError) {
  const Ran r = run(probe("--backend serial:/dev/ttyS0"));
  EXPECT_EQ(r.status, 64);
  EXPECT_EQ(r.err, "imufuse probe: --backend: unknown backend 'serial:/dev/ttyS0'\n");
}

}  // namespace
