// Who gets a connection slot (admission.hpp), the socket keys it reads, and
// the throttle that keeps a flood of refusals to one log line per interval.
#include <gtest/gtest.h>

#include "admission.hpp"
#include "daemon_config.hpp"
#include "log.hpp"

using imufuse::daemon::admit;
using imufuse::daemon::Admission;
using imufuse::daemon::LogThrottle;
using imufuse::daemon::refusal_reason;

namespace {

imufuse::config::SocketConfig limits(int max, int per_uid, std::optional<int> reserved = std::nullopt) {
  imufuse::config::SocketConfig c;
  c.max_clients = max;
  c.max_clients_per_uid = per_uid;
  c.reserved_admin_slots = reserved;
  return c;
}

std::string error_of(const std::string& text) {
  try {
    imufuse::config::parse_config(text, "test.conf");
  } catch (const imufuse::config::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Admission, OneUidHoldsAtMostItsShare) {
  const auto c = limits(64, 16, 4);
  EXPECT_EQ(admit(c, 15, 15, false), Admission::Admitted);
  EXPECT_EQ(admit(c, 16, 16, false), Admission::UidFull);
  EXPECT_EQ(admit(c, 16, 0, false), Admission::Admitted);  // another uid
  EXPECT_EQ(admit(c, 16, 16, true), Admission::Admitted);  // admins have no share, only the total
}

TEST(Admission, TheLastSlotsAreForAdmins) {
  const auto c = limits(64, 100, 4);
  EXPECT_EQ(admit(c, 59, 0, false), Admission::Admitted);
  EXPECT_EQ(admit(c, 60, 0, false), Admission::NonAdminFull);
  EXPECT_EQ(admit(c, 60, 0, true), Admission::Admitted);
  EXPECT_EQ(admit(c, 63, 0, true), Admission::Admitted);
  EXPECT_EQ(admit(c, 64, 0, true), Admission::Full);
}

TEST(Admission, TheDefaultReserveLeavesOneSlotForEveryoneElse) {
  EXPECT_EQ(limits(64, 16).admin_slots(), 4);
  EXPECT_EQ(limits(2, 16).admin_slots(), 1);
  EXPECT_EQ(limits(1, 16).admin_slots(), 0);
  EXPECT_EQ(admit(limits(1, 16), 0, 0, false), Admission::Admitted);
}

TEST(Admission, RefusalsNameTheKey) {
  const auto c = limits(64, 16, 4);
  EXPECT_NE(refusal_reason(Admission::UidFull, c, 1000).find("uid 1000 (socket.max_clients_per_uid = 16)"),
            std::string::npos);
  EXPECT_NE(refusal_reason(Admission::NonAdminFull, c, 1000).find("socket.reserved_admin_slots"), std::string::npos);
  // "too many clients" is what clients of 1.x have seen for a full server.
  for (auto a : {Admission::Full, Admission::NonAdminFull})
    EXPECT_EQ(refusal_reason(a, c, 0).rfind("too many clients", 0), 0u);
  EXPECT_EQ(refusal_reason(Admission::Admitted, c, 0), "");
}

TEST(Admission, SocketKeysAndTheirChecks) {
  const auto c = imufuse::config::parse_config(
      "[socket]\nmax_clients = 10\nmax_clients_per_uid = 3\nreserved_admin_slots = 2\nidle_timeout = 1.5\n", "t");
  EXPECT_EQ(c.socket.max_clients_per_uid, 3);
  EXPECT_EQ(c.socket.admin_slots(), 2);
  EXPECT_EQ(c.socket.idle_timeout_s, 1.5);
  const auto d = imufuse::config::parse_config("", "t");
  EXPECT_EQ(d.socket.max_clients_per_uid, 16);
  EXPECT_EQ(d.socket.admin_slots(), 4);
  EXPECT_EQ(d.socket.idle_timeout_s, 60);
  EXPECT_EQ(error_of("[socket]\nmax_clients = 4\nreserved_admin_slots = 4\n"),
            "test.conf:3:24: socket.reserved_admin_slots: must be below socket.max_clients (4), or no one but an "
            "admin could connect");
  EXPECT_NE(error_of("[socket]\nmax_clients_per_uid = 0\n").find("test.conf:2:23: socket.max_clients_per_uid"),
            std::string::npos);
  EXPECT_NE(error_of("[socket]\nidle_timeout = -1\n").find("test.conf:2:16: socket.idle_timeout"), std::string::npos);
}

TEST(LogThrottle, OneLinePerIntervalAndTheCountOfTheRest) {
  LogThrottle t(10);
  EXPECT_TRUE(t.allow(100));
  EXPECT_EQ(t.suppressed(), 0u);
  EXPECT_FALSE(t.allow(101));
  EXPECT_FALSE(t.allow(109));
  EXPECT_TRUE(t.allow(110));
  EXPECT_EQ(t.suppressed(), 2u);
  EXPECT_TRUE(t.allow(500));
  EXPECT_EQ(t.suppressed(), 0u);
}
