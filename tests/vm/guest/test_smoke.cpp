// The guest itself: the kernel interfaces the other groups rely on are there.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include "gpio_sim_chip.hpp"

namespace imufuse::vmtest {

TEST(Guest, GpioSimChipAppearsAndFollowsPull) {
  GpioSimChip chip("smoke", 8);
  struct stat st{};
  ASSERT_EQ(::stat(chip.dev_path().c_str(), &st), 0) << chip.dev_path();
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  chip.set_pull(3, true);
  EXPECT_EQ(chip.value(3), 1);
  EXPECT_TRUE(chip.pulled_up(3));
  chip.set_pull(3, false);
  EXPECT_EQ(chip.value(3), 0);
}

}  // namespace imufuse::vmtest
