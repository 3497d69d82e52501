#include "guest_support.hpp"

#include <fcntl.h>
#include <glob.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <stdexcept>

namespace imufuse::vmtest {

std::string guest_binary(const std::string& name) {
  const char* dir = std::getenv("IMUFUSE_BIN_DIR");
  return std::string(dir ? dir : "/imufuse/bin") + "/" + name;
}

std::string run_output(const std::string& command, int* status) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + command);
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int rc = ::pclose(p);
  if (status) *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return out;
}

std::vector<std::string> adapters_named(const std::string& name_prefix) {
  std::map<int, std::string> found;
  glob_t g{};
  if (::glob("/sys/bus/i2c/devices/i2c-*/name", 0, nullptr, &g) == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) {
      const std::string path = g.gl_pathv[i];
      std::ifstream f(path);
      std::string name;
      if (!std::getline(f, name) || name.rfind(name_prefix, 0) != 0) continue;
      const std::string rest = name.substr(name_prefix.size());
      const int order = rest.empty() ? 0 : std::atoi(rest.c_str());
      const auto dir = path.substr(0, path.size() - 5);  // without "/name"
      found[order] = "/dev/" + dir.substr(dir.rfind('/') + 1);
    }
  }
  ::globfree(&g);
  std::vector<std::string> out;
  for (const auto& [order, dev] : found) out.push_back(dev);
  return out;
}

std::array<std::uint8_t, 14> MpuCounts::bytes() const {
  const std::array<std::int16_t, 7> words = {accel[0], accel[1], accel[2], temp, gyro[0], gyro[1], gyro[2]};
  std::array<std::uint8_t, 14> out{};
  for (std::size_t i = 0; i < words.size(); ++i) {
    const auto w = static_cast<std::uint16_t>(words[i]);
    out[2 * i] = static_cast<std::uint8_t>(w >> 8);
    out[2 * i + 1] = static_cast<std::uint8_t>(w & 0xFF);
  }
  return out;
}

void i2c_write_registers(const std::string& dev, std::uint8_t address, std::uint8_t reg,
                         const std::vector<std::uint8_t>& values) {
  const int fd = ::open(dev.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + dev);
  std::vector<std::uint8_t> buf;
  buf.push_back(reg);
  buf.insert(buf.end(), values.begin(), values.end());
  i2c_msg msg{address, 0, static_cast<__u16>(buf.size()), buf.data()};
  i2c_rdwr_ioctl_data data{&msg, 1};
  const int rc = ::ioctl(fd, I2C_RDWR, &data);
  ::close(fd);
  if (rc != 1) throw std::runtime_error("I2C_RDWR write to " + dev + " failed");
}

}  // namespace imufuse::vmtest
