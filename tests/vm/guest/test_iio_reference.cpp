// The kernel's own IIO device as the reference for our mirror (issue 11 item
// 5, docs/iio-mirror.md). The kernel's inv_mpu6050 driver is bound to an
// MPU-6050 register map on the stock i2c-stub; imufused --simulate writes its
// mirror into a scratch directory; then every attribute the kernel's device
// and our physical sensor's device (iio:device1) both have must be printed
// in the same format. A difference fails the test unless kKnownDifferences
// lists it with its reason, and a listed difference that has gone away fails
// too, so the list and the document cannot drift from what the kernel does.
//
// What counts as an attribute: the regular files directly in the device's
// directory. Not its subdirectories (buffer/, buffer0/, scan_elements/,
// trigger/, power/: the kernel's buffered-capture and runtime-PM interfaces,
// which a mirror of files cannot offer), not its symlinks (subsystem, driver,
// of_node), and not the driver core's `dev` and `uevent`, which every sysfs
// device has and which belong to no IIO ABI.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "gpio_sim_chip.hpp"
#include "guest_support.hpp"
#include "imufuse/drivers/i2c_dev_bus.hpp"
#include "imufuse/drivers/mpu_registers.hpp"
#include "temp_dir.hpp"

namespace imufuse::vmtest {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
namespace mpu = imufuse::drivers::mpu;

// Attributes that both devices have and print differently, on purpose.
struct KnownDifference {
  const char* name;
  const char* reason;
};
constexpr KnownDifference kKnownDifferences[] = {
    {"current_timestamp_clock",
     "6.1's iio_show_timestamp_clock() returns sizeof(\"realtime\\n\"), so the kernel's file ends in a NUL byte "
     "after the newline; ours ends at the newline, as every other attribute does"},
    {"in_accel_scale",
     "the kernel prints IIO_VAL_INT_PLUS_MICRO from a table in whole micro units (598 for +-2 g, exact 598.55); "
     "SPEC 3 wants the exact datasheet sensitivity, so ours has nano digits (IIO_VAL_INT_PLUS_NANO, as the "
     "kernel's own in_anglvel_scale)"},
    {"in_temp_offset",
     "the kernel prints the integer 12420 (IIO_VAL_INT); the datasheet's 36.53 degC is 12420.2 LSB, and SPEC 3 "
     "wants it exact, so ours has micro digits (IIO_VAL_INT_PLUS_MICRO, legal for an offset)"},
    {"in_temp_scale",
     "the kernel prints 1000/340 m degC per LSB with micro digits (2.941176); ours has nano digits "
     "(2.941176471), exact to the datasheet as SPEC 3 asks"},
};

// The names SPEC 4 says follow the inv_mpu6050 driver: they must be on both sides.
constexpr const char* kSpecNames[] = {
    "name",           "in_accel_x_raw",          "in_accel_y_raw",          "in_accel_z_raw",
    "in_accel_scale", "in_anglvel_x_raw",        "in_anglvel_y_raw",        "in_anglvel_z_raw",
    "in_anglvel_scale", "in_temp_raw",           "in_temp_offset",          "in_temp_scale",
    "in_accel_mount_matrix", "in_anglvel_mount_matrix", "sampling_frequency", "sampling_frequency_available",
    "current_timestamp_clock",
};

constexpr std::uint8_t kAccelXHigh = 0x12, kAccelXLow = 0x34;  // in_accel_x_raw 4660
constexpr std::uint8_t kGyroZHigh = 0xFF, kGyroZLow = 0xFE;    // in_anglvel_z_raw -2

// ---- the format classifier ------------------------------------------------

// "integer", "decimal/N" (N digits after the point, as the kernel's
// IIO_VAL_INT_PLUS_MICRO prints 6 and _NANO 9), or "" for no number.
std::string number_format(std::string_view t) {
  std::size_t i = !t.empty() && t[0] == '-' ? 1 : 0;
  const std::size_t digits = i;
  while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i;
  if (i == digits) return "";
  if (i == t.size()) return "integer";
  if (t[i] != '.') return "";
  const std::size_t fraction = ++i;
  while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i]))) ++i;
  if (i != t.size() || i == fraction) return "";
  return "decimal/" + std::to_string(i - fraction);
}

std::vector<std::string_view> split(std::string_view t, std::string_view sep) {
  std::vector<std::string_view> out;
  for (std::size_t at = 0;;) {
    const std::size_t next = t.find(sep, at);
    out.push_back(t.substr(at, next == std::string_view::npos ? std::string_view::npos : next - at));
    if (next == std::string_view::npos) return out;
    at = next + sep.size();
  }
}

bool is_word(std::string_view t) {
  if (t.empty() || !std::islower(static_cast<unsigned char>(t[0]))) return false;
  for (const char c : t)
    if (!std::islower(static_cast<unsigned char>(c)) && !std::isdigit(static_cast<unsigned char>(c)) && c != '_' &&
        c != '-')
      return false;
  return true;
}

// The shape of an attribute's text, what a program parsing it relies on:
// a number (integer or decimal/N), a mount matrix "a, b, c; d, e, f; g, h, i"
// (iio_show_mount_matrix), a space-separated list of numbers (the
// *_available attributes), a word, or text; ended by the newline the kernel
// ends every value with, or by something else.
std::string value_format(std::string_view text) {
  if (text.empty()) return "empty";
  std::string tail;
  if (text.ends_with("\n")) {
    text.remove_suffix(1);
  } else if (text.ends_with(std::string_view("\n\0", 2))) {
    text.remove_suffix(2);
    tail = " + newline + NUL";
  } else {
    tail = " (no newline)";
  }
  if (std::string n = number_format(text); !n.empty()) return n + tail;
  const auto rows = split(text, "; ");
  bool matrix = rows.size() == 3;
  for (const auto row : rows) {
    const auto cells = split(row, ", ");
    matrix = matrix && cells.size() == 3;
    for (const auto c : cells) matrix = matrix && !number_format(c).empty();
  }
  if (matrix) return "mount matrix" + tail;
  const auto items = split(text, " ");
  if (items.size() > 1) {
    std::set<std::string> kinds;
    for (const auto item : items) kinds.insert(number_format(item));
    if (!kinds.contains("")) return "list of " + (kinds.size() == 1 ? *kinds.begin() : "mixed numbers") + tail;
  }
  return (is_word(text) ? "word" : "text") + tail;
}

// ---- reading the two trees --------------------------------------------------

struct Attribute {
  std::string text;  // as read, newline included
  int error = 0;     // errno of the read, 0 when it worked
};
using Attributes = std::map<std::string, Attribute>;

Attribute read_attribute(const fs::path& path) {
  Attribute a;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    a.error = errno;
    return a;
  }
  char buf[4096];
  ssize_t n = 0;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) a.text.append(buf, static_cast<std::size_t>(n));
  if (n < 0) a.error = errno;
  ::close(fd);
  return a;
}

// The attributes of one device directory, as the opening comment defines them.
Attributes read_attributes(const fs::path& dir) {
  Attributes out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || e.is_symlink()) continue;
    if (name == "dev" || name == "uevent" || name.starts_with('.')) continue;  // .x.tmp: a replace under way
    out[name] = read_attribute(e.path());
  }
  return out;
}

std::string format_of(const Attribute& a) {
  return a.error ? std::string("unreadable (") + std::strerror(a.error) + ")" : value_format(a.text);
}

std::string shown(const Attribute* a) {
  if (!a) return "-";
  if (a->error) return std::string("<") + std::strerror(a->error) + ">";
  std::string_view v = a->text;
  if (v.ends_with('\n')) v.remove_suffix(1);
  std::string t;
  for (const char c : v) {
    if (c == '\n') t += "\\n";
    else if (c == '\0') t += "\\0";
    else t += c;
  }
  return t;
}

const KnownDifference* known_difference(const std::string& name) {
  for (const auto& k : kKnownDifferences)
    if (name == k.name) return &k;
  return nullptr;
}

void write_sysfs(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text << '\n';
  f.flush();
  if (!f) throw std::runtime_error("cannot write '" + text + "' to " + path);
}

std::optional<fs::path> iio_device_named(const std::string& name) {
  if (!fs::exists("/sys/bus/iio/devices")) return std::nullopt;
  for (const auto& e : fs::directory_iterator("/sys/bus/iio/devices")) {
    if (!e.path().filename().string().starts_with("iio:device")) continue;
    const Attribute n = read_attribute(e.path() / "name");
    if (shown(&n) == name) return e.path();
  }
  return std::nullopt;
}

template <class Pred>
bool wait_for(Pred done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

}  // namespace

// The kernel's device: inv_mpu6050 bound to an MPU-6050 register map on the
// stock i2c-stub (its SMBus is all the driver's regmap needs). Everything is
// loaded and bound per test, and taken down after it.
class IioMirror : public ::testing::Test {
 protected:
  void SetUp() override {
    load_module("inv-mpu6050-i2c");
    driver_loaded_ = true;
    load_module("i2c-stub", "chip_addr=0x68");
    stub_loaded_ = true;
    const auto devs = adapters_named("SMBus stub driver");
    ASSERT_EQ(devs.size(), 1U) << "i2c-stub made no adapter";
    adapter_ = "/sys/bus/i2c/devices/" + fs::path(devs[0]).filename().string();
    {
      // The probe reads WHO_AM_I first; the data words let the test see the
      // kernel's driver read this map. Preloaded through our own backend,
      // which test_i2c_dev_kernel.cpp holds against raw ioctls.
      drivers::I2cDevBus preload;
      ASSERT_EQ(preload.open(devs[0]), 0);
      const std::pair<std::uint8_t, std::uint8_t> regs[] = {{mpu::reg::WHO_AM_I, mpu::who_am_i::MPU6050},
                                                            {mpu::reg::ACCEL_XOUT_H, kAccelXHigh},
                                                            {mpu::reg::ACCEL_XOUT_H + 1, kAccelXLow},
                                                            {mpu::reg::GYRO_ZOUT_L - 1, kGyroZHigh},
                                                            {mpu::reg::GYRO_ZOUT_L, kGyroZLow}};
      for (const auto& [reg, value] : regs) ASSERT_TRUE(preload.write_register(mpu::kAddress, reg, value).ok());
    }
    write_sysfs(adapter_ + "/new_device", "mpu6050 0x68");
    client_added_ = true;
    ASSERT_TRUE(wait_for([&] { return iio_device_named("mpu6050").has_value(); }, 5000ms))
        << "the kernel's inv_mpu6050 made no iio:device named mpu6050; dmesg:\n" << run_output("dmesg | tail -20");
    kernel_dir_ = *iio_device_named("mpu6050");
  }

  void TearDown() override {
    if (client_added_) {
      EXPECT_NO_THROW(write_sysfs(adapter_ + "/delete_device", "0x68"));
    }
    if (stub_loaded_) {
      EXPECT_NO_THROW(unload_module("i2c-stub"));
    }
    if (driver_loaded_) {
      EXPECT_NO_THROW(unload_module("inv-mpu6050-i2c"));
    }
  }

  fs::path kernel_dir_;

 private:
  std::string adapter_;
  bool driver_loaded_ = false, stub_loaded_ = false, client_added_ = false;
};

TEST_F(IioMirror, KernelDriverReadsTheStubsRegisterMap) {
  const Attributes k = read_attributes(kernel_dir_);
  ASSERT_TRUE(k.contains("in_accel_x_raw"));
  EXPECT_EQ(shown(&k.at("name")), "mpu6050");
  EXPECT_EQ(shown(&k.at("in_accel_x_raw")), std::to_string(kAccelXHigh << 8 | kAccelXLow));
  EXPECT_EQ(shown(&k.at("in_anglvel_z_raw")), "-2");
}

TEST_F(IioMirror, SharedAttributesHaveTheKernelsFormats) {
  const Attributes kernel = read_attributes(kernel_dir_);

  test::TempDir tmp;
  test::DaemonProcess daemon(guest_binary("imufused"), {"--simulate"}, tmp.dir().string());
  const fs::path ours_dir = fs::path(daemon.mirror_path()) / "iio:device1";
  // The raw files appear with the first sample, after the constant ones.
  ASSERT_TRUE(wait_for([&] { return fs::exists(ours_dir / "in_temp_raw"); }, 10000ms)) << daemon.log();
  const Attributes ours = read_attributes(ours_dir);
  EXPECT_EQ(shown(&ours.at("name")), "mpu9150");

  std::set<std::string> names;
  for (const auto& [n, a] : kernel) names.insert(n);
  for (const auto& [n, a] : ours) names.insert(n);

  std::vector<std::string> kernel_only, ours_only;
  const Attribute release = read_attribute("/proc/sys/kernel/osrelease");
  std::printf("[ compare  ] %s (kernel %s) against %s\n", kernel_dir_.c_str(), shown(&release).c_str(),
              ours_dir.c_str());
  std::printf("%-42s | %-40s | %-40s | %s\n", "attribute", "kernel inv_mpu6050", "imufused mirror", "format");
  for (const std::string& n : names) {
    const auto k = kernel.find(n);
    const auto o = ours.find(n);
    const Attribute* ka = k == kernel.end() ? nullptr : &k->second;
    const Attribute* oa = o == ours.end() ? nullptr : &o->second;
    std::string verdict;
    if (!ka) {
      ours_only.push_back(n);
      verdict = "ours only: " + format_of(*oa);
    } else if (!oa) {
      kernel_only.push_back(n);
      verdict = "kernel only: " + format_of(*ka);
    } else if (format_of(*ka) == format_of(*oa)) {
      verdict = "same: " + format_of(*ka);
      EXPECT_EQ(known_difference(n), nullptr)
          << n << " is listed as a known difference but is the same now: take it out of kKnownDifferences and "
          << "docs/iio-mirror.md";
    } else {
      verdict = "DIFFERENT: kernel " + format_of(*ka) + ", ours " + format_of(*oa);
      if (known_difference(n)) {
        verdict += " (known)";
      } else {
        ADD_FAILURE() << n << ": kernel '" << shown(ka) << "' (" << format_of(*ka) << "), ours '" << shown(oa)
                      << "' (" << format_of(*oa) << ")";
      }
    }
    std::printf("%-42s | %-40s | %-40s | %s\n", n.c_str(), shown(ka).c_str(), shown(oa).c_str(), verdict.c_str());
  }
  auto print_list = [](const char* what, const std::vector<std::string>& v) {
    std::printf("[ compare  ] %s (%zu):", what, v.size());
    for (const auto& n : v) std::printf(" %s", n.c_str());
    std::printf("\n");
  };
  print_list("kernel only", kernel_only);
  print_list("ours only", ours_only);
  // Not compared (it is no physical part), but what it adds is in the document.
  std::vector<std::string> fused_only;
  for (const auto& [n, a] : read_attributes(fs::path(daemon.mirror_path()) / "iio:device0"))
    if (!kernel.contains(n)) fused_only.push_back(n + "=" + shown(&a));
  print_list("ours only, on the fused iio:device0", fused_only);
  for (const auto& k : kKnownDifferences) {
    std::printf("[ compare  ] known difference %s: %s\n", k.name, k.reason);
    EXPECT_TRUE(kernel.contains(k.name) && ours.contains(k.name))
        << k.name << " is listed as a known difference but is not on both sides";
  }
  for (const char* n : kSpecNames) {
    EXPECT_TRUE(kernel.contains(n)) << n << ": SPEC 4 names it after the kernel's driver, which lacks it";
    EXPECT_TRUE(ours.contains(n)) << n << ": SPEC 4 requires it in the mirror";
  }

  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(5000ms), 0) << daemon.log();
}

}  // namespace imufuse::vmtest
