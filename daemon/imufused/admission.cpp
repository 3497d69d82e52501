#include "admission.hpp"

namespace imufuse::daemon {

Admission admit(const config::SocketConfig& limits, std::size_t open, std::size_t open_by_uid, bool admin) {
  const auto total = static_cast<std::size_t>(limits.max_clients);
  if (open >= total) return Admission::Full;
  if (admin) return Admission::Admitted;
  if (open >= total - static_cast<std::size_t>(limits.admin_slots())) return Admission::NonAdminFull;
  if (open_by_uid >= static_cast<std::size_t>(limits.max_clients_per_uid)) return Admission::UidFull;
  return Admission::Admitted;
}

std::string refusal_reason(Admission a, const config::SocketConfig& limits, uid_t uid) {
  switch (a) {
    case Admission::Admitted:
      return "";
    case Admission::Full:
      return "too many clients (socket.max_clients = " + std::to_string(limits.max_clients) + ")";
    case Admission::NonAdminFull:
      return "too many clients (socket.max_clients = " + std::to_string(limits.max_clients) + ", of which " +
             std::to_string(limits.admin_slots()) + " are kept for admins: socket.reserved_admin_slots)";
    case Admission::UidFull:
      return "too many connections from uid " + std::to_string(uid) +
             " (socket.max_clients_per_uid = " + std::to_string(limits.max_clients_per_uid) + ")";
  }
  return "";
}

}  // namespace imufuse::daemon
