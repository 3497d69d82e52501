// SPDX-License-Identifier: GPL-2.0
/*
 * imufuse_i2c_stub - a bank of fake I2C adapters for the imufuse VM tests.
 *
 * The kernel's own i2c-stub only implements SMBus transfers (it has no
 * master_xfer), so the I2C_RDWR ioctl of /dev/i2c-N fails on it, and it
 * offers a single adapter.  This module registers several adapters that
 * speak plain I2C messages, each with one MPU-class register-map device
 * (default address 0x68).  SMBus calls, e.g. from inv_mpu6050's regmap,
 * are emulated on top of master_xfer by i2c-core.
 *
 * Device model: 256 byte-wide registers, all zero at load, and a register
 * pointer.  A write message sets the pointer from its first byte and stores
 * the remaining bytes from there on; a read message returns bytes from the
 * pointer.  The pointer auto-increments and wraps at 256.  A zero-length
 * message (SMBus quick) is just ACKed.  Several messages in one transfer
 * form a combined transaction with repeated START, so write-then-read works.
 */

#include <linux/errno.h>
#include <linux/i2c.h>
#include <linux/init.h>
#include <linux/kernel.h>
#include <linux/module.h>
#include <linux/moduleparam.h>
#include <linux/slab.h>
#include <linux/spinlock.h>

#define STUB_NR_REGS	256
#define STUB_MAX_ADAPTERS	8

static unsigned int adapters = 4;
module_param(adapters, uint, 0444);
MODULE_PARM_DESC(adapters, "Number of adapters to register (1..8, default 4)");

static unsigned short address = 0x68;
module_param(address, ushort, 0444);
MODULE_PARM_DESC(address, "7-bit address of the device on each adapter (default 0x68)");

struct stub_bus {
	struct i2c_adapter adap;
	/*
	 * i2c-core already holds the adapter bus lock around master_xfer, so
	 * transfers on one adapter never overlap; the spinlock makes the
	 * register map's protection explicit and is safe in any context.
	 */
	spinlock_t lock;
	bool registered;
	u8 ptr;
	u8 regs[STUB_NR_REGS];
};

static struct stub_bus *stub_buses;

static void stub_write(struct stub_bus *bus, const struct i2c_msg *msg)
{
	u16 i;

	if (!msg->len)
		return;
	bus->ptr = msg->buf[0];
	for (i = 1; i < msg->len; i++)
		bus->regs[bus->ptr++] = msg->buf[i];	/* u8 wraps at 256 */
}

static void stub_read(struct stub_bus *bus, struct i2c_msg *msg)
{
	u16 i;

	for (i = 0; i < msg->len; i++)
		msg->buf[i] = bus->regs[bus->ptr++];
}

static int stub_xfer(struct i2c_adapter *adap, struct i2c_msg *msgs, int num)
{
	struct stub_bus *bus = i2c_get_adapdata(adap);
	unsigned long flags;
	int i, ret = num;

	spin_lock_irqsave(&bus->lock, flags);
	for (i = 0; i < num; i++) {
		struct i2c_msg *msg = &msgs[i];

		/* Nothing else answers on this bus: address NACK. */
		if ((msg->flags & I2C_M_TEN) || msg->addr != address) {
			ret = -ENXIO;
			break;
		}
		/* Flags needing functionality we do not advertise. */
		if (msg->flags & (I2C_M_RECV_LEN | I2C_M_NOSTART)) {
			ret = -EOPNOTSUPP;
			break;
		}
		if (msg->flags & I2C_M_RD)
			stub_read(bus, msg);
		else
			stub_write(bus, msg);
	}
	spin_unlock_irqrestore(&bus->lock, flags);

	return ret;
}

static u32 stub_func(struct i2c_adapter *adap)
{
	return I2C_FUNC_I2C | I2C_FUNC_SMBUS_EMUL;
}

static const struct i2c_algorithm stub_algo = {
	.master_xfer	= stub_xfer,
	.functionality	= stub_func,
};

static void stub_remove_all(void)
{
	unsigned int i;

	for (i = 0; i < adapters; i++)
		if (stub_buses[i].registered)
			i2c_del_adapter(&stub_buses[i].adap);
	kfree(stub_buses);
	stub_buses = NULL;
}

static int __init stub_init(void)
{
	unsigned int i;
	int ret;

	if (adapters < 1 || adapters > STUB_MAX_ADAPTERS) {
		pr_err("imufuse_i2c_stub: adapters=%u out of range 1..%d\n",
		       adapters, STUB_MAX_ADAPTERS);
		return -EINVAL;
	}
	if (address < 0x01 || address > 0x7f) {
		pr_err("imufuse_i2c_stub: address=0x%x is not a 7-bit address\n",
		       address);
		return -EINVAL;
	}

	stub_buses = kcalloc(adapters, sizeof(*stub_buses), GFP_KERNEL);
	if (!stub_buses)
		return -ENOMEM;

	for (i = 0; i < adapters; i++) {
		struct stub_bus *bus = &stub_buses[i];

		spin_lock_init(&bus->lock);
		bus->adap.owner = THIS_MODULE;
		bus->adap.class = I2C_CLASS_HWMON;
		bus->adap.algo = &stub_algo;
		snprintf(bus->adap.name, sizeof(bus->adap.name),
			 "imufuse-i2c-stub %u", i);
		i2c_set_adapdata(&bus->adap, bus);

		ret = i2c_add_adapter(&bus->adap);
		if (ret) {
			pr_err("imufuse_i2c_stub: adding adapter %u failed: %d\n",
			       i, ret);
			stub_remove_all();
			return ret;
		}
		bus->registered = true;
	}

	pr_info("imufuse_i2c_stub: %u adapter(s), device at 0x%02x on each\n",
		adapters, address);
	return 0;
}

static void __exit stub_exit(void)
{
	stub_remove_all();
}

module_init(stub_init);
module_exit(stub_exit);

MODULE_DESCRIPTION("Multi-adapter I2C register-map stub with plain I2C transfers");
MODULE_LICENSE("GPL");
