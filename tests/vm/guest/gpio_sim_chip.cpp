#include "gpio_sim_chip.hpp"

#include <glob.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace imufuse::vmtest {
namespace {

void write_attr(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.flush();
  if (!f) throw std::runtime_error("cannot write '" + text + "' to " + path);
}

std::string read_attr(const std::string& path) {
  std::ifstream f(path);
  std::string s;
  if (!f || !std::getline(f, s)) throw std::runtime_error("cannot read " + path);
  return s;
}

}  // namespace

void load_module(const std::string& name, const std::string& params) {
  const std::string cmd = "modprobe " + name + (params.empty() ? "" : " " + params);
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("'" + cmd + "' failed");
}

void unload_module(const std::string& name) {
  const std::string cmd = "modprobe -r " + name;
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("'" + cmd + "' failed");
}

GpioSimChip::GpioSimChip(const std::string& name, unsigned lines) : lines_(lines) {
  struct stat st{};
  if (::stat("/sys/kernel/config/gpio-sim", &st) != 0) load_module("gpio-sim");
  config_dir_ = "/sys/kernel/config/gpio-sim/" + name;
  try {
    if (::mkdir(config_dir_.c_str(), 0755) != 0) throw std::runtime_error("cannot create " + config_dir_);
    const std::string bank = config_dir_ + "/bank0";
    if (::mkdir(bank.c_str(), 0755) != 0) throw std::runtime_error("cannot create " + bank);
    write_attr(bank + "/num_lines", std::to_string(lines));
    write_attr(bank + "/label", name);
    write_attr(config_dir_ + "/live", "1");
    chip_name_ = read_attr(bank + "/chip_name");
    sysfs_dir_ = "/sys/devices/platform/" + read_attr(config_dir_ + "/dev_name") + "/" + chip_name_;
    // The legacy sysfs class names each chip by its base; the label finds ours.
    glob_t g{};
    bool found = false;
    if (::glob("/sys/class/gpio/gpiochip*/label", 0, nullptr, &g) == 0) {
      for (std::size_t i = 0; i < g.gl_pathc && !found; ++i) {
        const std::string label_path = g.gl_pathv[i];
        if (read_attr(label_path) != name) continue;
        const std::string dir = label_path.substr(0, label_path.size() - 6);
        base_ = static_cast<unsigned>(std::stoul(read_attr(dir + "/base")));
        found = true;
      }
    }
    ::globfree(&g);
    if (!found) throw std::runtime_error("no /sys/class/gpio chip labelled " + name);
  } catch (...) {
    remove();
    throw;
  }
}

GpioSimChip::~GpioSimChip() { remove(); }

void GpioSimChip::remove() noexcept {
  try {
    write_attr(config_dir_ + "/live", "0");
  } catch (const std::exception&) {
  }
  ::rmdir((config_dir_ + "/bank0").c_str());
  ::rmdir(config_dir_.c_str());
}

std::string GpioSimChip::attribute_path(unsigned line, const std::string& attr) const {
  return sysfs_dir_ + "/sim_gpio" + std::to_string(line) + "/" + attr;
}

int GpioSimChip::value(unsigned line) const { return std::stoi(read_attr(attribute_path(line, "value"))); }

bool GpioSimChip::pulled_up(unsigned line) const { return read_attr(attribute_path(line, "pull")) == "pull-up"; }

void GpioSimChip::set_pull(unsigned line, bool up) const {
  write_attr(attribute_path(line, "pull"), up ? "pull-up" : "pull-down");
}

}  // namespace imufuse::vmtest
