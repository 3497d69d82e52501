// The mirror's umask, read from /proc/PID/status instead of being set and
// reset (which another thread creating a file in between would feel).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "iio_mirror.hpp"
#include "temp_dir.hpp"

using imufuse::daemon::umask_from_status;

TEST(UmaskFromStatus, ReadsTheUmaskLineInOctal) {
  imufuse::test::TempDir d;
  const std::string path = d.path("status");
  imufuse::test::write_file(path, "Name:\timufused\nUmask:\t0027\nState:\tS (sleeping)\n");
  EXPECT_EQ(umask_from_status(path.c_str()), std::optional<mode_t>(027));
}

TEST(UmaskFromStatus, NoUmaskLineOrNoFileIsNothing) {
  imufuse::test::TempDir d;
  const std::string path = d.path("status");
  imufuse::test::write_file(path, "Name:\timufused\nState:\tS (sleeping)\n");  // a kernel before 4.7
  EXPECT_EQ(umask_from_status(path.c_str()), std::nullopt);
  EXPECT_EQ(umask_from_status(d.path("missing").c_str()), std::nullopt);
}

TEST(UmaskFromStatus, ThisProcessShowsWhatItSet) {
  const mode_t old = ::umask(0037);
  const auto seen = umask_from_status("/proc/self/status");
  ::umask(old);
  ASSERT_TRUE(seen) << "this kernel has no Umask line in /proc/self/status";
  EXPECT_EQ(*seen, 0037u);
}
