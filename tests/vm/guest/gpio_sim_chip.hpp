// A simulated GPIO chip made through gpio-sim's configfs interface, the way
// libgpiod's own tests make theirs: live while the object lives. Its sysfs
// attributes are the "other side" of every line: `value` is the level on the
// line (what a driven output sets, or the pull of a released one) and `pull`
// is the line's bias, which stands in for an external device driving it.
#pragma once

#include <string>

namespace imufuse::vmtest {

class GpioSimChip {
 public:
  // A chip with `lines` lines under /sys/kernel/config/gpio-sim/<name>.
  // Throws std::runtime_error when gpio-sim is missing or refuses.
  GpioSimChip(const std::string& name, unsigned lines);
  ~GpioSimChip();
  GpioSimChip(const GpioSimChip&) = delete;
  GpioSimChip& operator=(const GpioSimChip&) = delete;

  const std::string& chip_name() const { return chip_name_; }  // "gpiochipN"
  std::string dev_path() const { return "/dev/" + chip_name_; }
  unsigned lines() const { return lines_; }
  // Global GPIO number of line 0 (what gpiolib's trace events print).
  unsigned base() const { return base_; }

  int value(unsigned line) const;          // 0 or 1
  bool pulled_up(unsigned line) const;     // pull attribute reads "pull-up"
  void set_pull(unsigned line, bool up) const;
  std::string attribute_path(unsigned line, const std::string& attr) const;

 private:
  void remove() noexcept;

  std::string config_dir_;
  std::string chip_name_;
  std::string sysfs_dir_;  // /sys/devices/platform/gpio-sim.K/gpiochipN
  unsigned lines_ = 0;
  unsigned base_ = 0;
};

// Loads a kernel module with its parameters (modprobe); throws on failure.
void load_module(const std::string& name, const std::string& params = "");
void unload_module(const std::string& name);

}  // namespace imufuse::vmtest
