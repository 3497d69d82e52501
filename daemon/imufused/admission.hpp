// Who may take one of the server's connection slots (docs/protocol.md,
// "Connections"). The socket is usually open to every local user, so:
//  - a non-admin uid holds at most socket.max_clients_per_uid connections,
//    and one user's idle connections cannot lock the others out;
//  - the last socket.reserved_admin_slots of socket.max_clients are only for
//    admins (uid 0 or socket.admin_group, PeerCredentials::admin), so that
//    `status` and `set` from an admin get in when everyone else is refused;
//  - admins are bounded by socket.max_clients alone.
// Pure: the server passes what it holds, so the rule is testable alone.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <string>

#include "daemon_config.hpp"

namespace imufuse::daemon {

enum class Admission { Admitted, Full, NonAdminFull, UidFull };

// `open`: connections held now; `open_by_uid`: of those, the non-admin ones of
// this peer's uid.
Admission admit(const config::SocketConfig& limits, std::size_t open, std::size_t open_by_uid, bool admin);

// The one-line reason a refused peer gets in its ERROR (and the log).
std::string refusal_reason(Admission a, const config::SocketConfig& limits, uid_t uid);

}  // namespace imufuse::daemon
