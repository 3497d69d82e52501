// The checks of a loaded config that need more than its text: the machine's
// groups (check_on_host) and the pipeline's own configure() (check_pipeline).
// imufused runs both before --check-config answers and before a start.
#include <grp.h>

#include <cerrno>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_config.hpp"

namespace imufuse::config {

namespace {

bool group_exists(const std::string& name) {
  // A group with many members (LDAP) needs more than any fixed buffer.
  for (std::size_t size = 16384; size <= (std::size_t{1} << 26); size *= 2) {
    std::vector<char> buf(size);
    group g{};
    group* out = nullptr;
    const int e = getgrnam_r(name.c_str(), &g, buf.data(), buf.size(), &out);
    if (e != ERANGE) return e == 0 && out;
  }
  return true;  // too big to read is not "no such group"
}

}  // namespace

std::vector<std::string> check_on_host(const DaemonConfig& c) {
  std::vector<std::string> warnings;
  auto where = [&](const char* key) {
    const auto at = c.positions.find(key);
    return at != c.positions.end() ? at->second : c.source;
  };
  // The socket's group is what lets its clients in: without it the daemon
  // would serve a socket nobody meant to be able to use.
  if (!c.socket.group.empty() && !group_exists(c.socket.group))
    throw ConfigError(where("socket.group") + ": socket.group: no group '" + c.socket.group +
                      "' on this system; create it (the package's sysusers.d does) or remove the key for the "
                      "daemon's own group");
  // Without the admin group only root may `set`: a daemon that still serves.
  if (!c.socket.admin_group.empty() && !group_exists(c.socket.admin_group))
    warnings.push_back(where("socket.admin_group") + ": socket.admin_group: no group '" + c.socket.admin_group +
                       "' on this system: only root may use `set`");
  return warnings;
}

void check_pipeline(const DaemonConfig& c) {
  const fusion::PipelineConfig p = to_pipeline_config(c);
  // A Pipeline holds its filters and the health model's arrays: kilobytes,
  // not for the stack.
  const auto pipeline = std::make_unique<fusion::Pipeline>();
  if (const fusion::PipelineError e = pipeline->configure(p); e != fusion::PipelineError::None) {
    std::string why = fusion::pipeline_error_string(e);
    if (e == fusion::PipelineError::Health) why += std::string(": ") + fusion::health_config_error(p);
    std::ostringstream rate;
    rate << c.rate_hz;
    throw ConfigError(c.source + ": fusion: " + why + " (acquisition.rate " + rate.str() + " Hz)");
  }
}

}  // namespace imufuse::config
