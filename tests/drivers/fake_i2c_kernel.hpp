// An ioctl-level fake of the kernel's i2c-dev: adapters by path, each with a
// functionality mask and a simulated device, answering I2C_FUNCS, I2C_SLAVE,
// I2C_RDWR and I2C_SMBUS the way drivers/i2c/i2c-dev.c does.
#pragma once

#include <linux/i2c-dev.h>
#include <linux/i2c.h>

#include <sched.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "imufuse/drivers/i2c_syscalls.hpp"
#include "imufuse/drivers/sim/sim_i2c_device.hpp"

namespace imufuse::drivers::test {

struct FakeAdapter {
  std::string path;
  unsigned long funcs = I2C_FUNC_I2C | I2C_FUNC_SMBUS_EMUL;
  sim::SimI2cDevice* device = nullptr;
  int open_error = 0;      // errno that open() fails with
  int transfer_error = 0;  // errno every transfer fails with (ETIMEDOUT, EIO, ...)
  int nack_errno = ENXIO;  // what this adapter's driver reports a NACK as
  bool address_claimed = false;  // a kernel driver owns the address: I2C_SLAVE -> EBUSY
  int slave = -1;
  std::atomic<int> rdwr_calls{0}, smbus_calls{0};
  std::atomic<int> rdwr_policy{-1};  // scheduling policy of the thread that made the last I2C_RDWR
  std::vector<int> last_rdwr_flags;  // i2c_msg.flags of the last I2C_RDWR
};

class FakeI2cKernel {
 public:
  explicit FakeI2cKernel(std::size_t adapters) : adapters_(adapters) {}
  FakeAdapter& adapter(std::size_t i) { return adapters_[i]; }

  I2cSyscalls syscalls() { return I2cSyscalls{this, &open_fn, &close_fn, &ioctl_fn}; }

 private:
  static constexpr int kFdBase = 100;

  static int open_fn(void* ctx, const char* path, int) {
    auto* k = static_cast<FakeI2cKernel*>(ctx);
    for (std::size_t i = 0; i < k->adapters_.size(); ++i) {
      if (k->adapters_[i].path == path) {
        return k->adapters_[i].open_error ? -k->adapters_[i].open_error : kFdBase + static_cast<int>(i);
      }
    }
    return -ENOENT;
  }
  static int close_fn(void*, int) { return 0; }

  static int transfer(FakeAdapter& a, std::uint16_t addr, bool read, std::uint8_t* buf, std::size_t len) {
    if (!a.device || !a.device->select(static_cast<std::uint8_t>(addr), read)) return -a.nack_errno;
    for (std::size_t i = 0; i < len; ++i) {
      if (read) {
        buf[i] = a.device->read();
      } else if (!a.device->write(buf[i])) {
        return -a.nack_errno;
      }
    }
    return 0;
  }

  static int ioctl_fn(void* ctx, int fd, unsigned long request, void* arg) {
    auto& a = static_cast<FakeI2cKernel*>(ctx)->adapters_.at(static_cast<std::size_t>(fd - kFdBase));
    switch (request) {
      case I2C_FUNCS:
        *static_cast<unsigned long*>(arg) = a.funcs;
        return 0;
      case I2C_SLAVE:
        if (a.address_claimed) return -EBUSY;
        a.slave = static_cast<int>(reinterpret_cast<unsigned long>(arg));
        return 0;
      case I2C_RDWR: {
        ++a.rdwr_calls;
        a.rdwr_policy = sched_getscheduler(0);
        if (!(a.funcs & I2C_FUNC_I2C)) return -EOPNOTSUPP;
        if (a.transfer_error) return -a.transfer_error;
        auto* data = static_cast<i2c_rdwr_ioctl_data*>(arg);
        a.last_rdwr_flags.clear();
        int rc = 0;
        for (std::uint32_t m = 0; m < data->nmsgs && rc == 0; ++m) {
          const i2c_msg& msg = data->msgs[m];
          a.last_rdwr_flags.push_back(msg.flags);
          rc = transfer(a, msg.addr, msg.flags & I2C_M_RD, msg.buf, msg.len);
        }
        if (a.device) a.device->stop();  // one STOP at the end: repeated START between messages
        return rc < 0 ? rc : static_cast<int>(data->nmsgs);
      }
      case I2C_SMBUS: {
        ++a.smbus_calls;
        if (a.transfer_error) return -a.transfer_error;
        auto* args = static_cast<i2c_smbus_ioctl_data*>(arg);
        const auto addr = static_cast<std::uint16_t>(a.slave);
        int rc = -EOPNOTSUPP;  // anything but the two transfers this backend makes
        if (args->size == I2C_SMBUS_BYTE_DATA && args->read_write == I2C_SMBUS_WRITE) {
          std::uint8_t buf[2] = {args->command, args->data->byte};
          rc = transfer(a, addr, false, buf, 2);
        } else if (args->size == I2C_SMBUS_I2C_BLOCK_DATA && args->read_write == I2C_SMBUS_READ) {
          std::uint8_t reg = args->command;
          if (!(a.funcs & I2C_FUNC_SMBUS_READ_I2C_BLOCK) || args->data->block[0] > I2C_SMBUS_BLOCK_MAX) rc = -EINVAL;
          else rc = transfer(a, addr, false, &reg, 1);
          if (rc == 0) rc = transfer(a, addr, true, &args->data->block[1], args->data->block[0]);
        }
        if (a.device) a.device->stop();
        return rc;
      }
      default:
        return -ENOTTY;
    }
  }

  std::vector<FakeAdapter> adapters_;
};

}  // namespace imufuse::drivers::test
