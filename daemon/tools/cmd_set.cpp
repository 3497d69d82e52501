// imufuse set: changes the daemon's filter bandwidths or decimation.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>
#include <vector>

#include "cli_options.hpp"
#include "client_messages.hpp"
#include "commands.hpp"
#include "daemon_client.hpp"
#include "quote.hpp"

namespace imufuse::tools {
namespace {

constexpr const char* kCmd = "set";

constexpr const char* kSynopsis =
    "imufuse set SETTING VALUE [SETTING VALUE ...] [--socket PATH]\n\n"
    "settings:\n"
    "  gyro-bandwidth HZ    the gyro filter's bandwidth (below half the sample rate)\n"
    "  accel-bandwidth HZ   the accelerometer filter's bandwidth\n"
    "  decimate N           publish every Nth fused sample to every client (1 to 100000)\n\n"
    "The daemon applies them together, or none of them, and the new settings are\n"
    "printed. Only root and members of the daemon's admin group may change them\n"
    "(exit 77 otherwise); a value it does not accept exits 64.";

bool full_parse(std::string_view s, auto& out) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

// Fills `set` from NAME VALUE pairs; a one-line reason on failure.
bool parse_settings(const std::vector<std::string>& args, codec::SetCommand& set, std::string& err) {
  if (args.empty() || args.size() % 2) {
    err = args.empty() ? "nothing to set (try 'imufuse set --help')" : codec::quote(args.back()) + " needs a value";
    return false;
  }
  for (std::size_t i = 0; i < args.size(); i += 2) {
    const std::string& name = args[i];
    const std::string& value = args[i + 1];
    if (name == "gyro-bandwidth" || name == "accel-bandwidth") {
      double hz = 0;
      // The range is the daemon's to judge (fusion::bandwidth_error, at its rate).
      if (!full_parse(value, hz) || !std::isfinite(hz)) {
        err = name + ": " + codec::quote(value) + " is not a number of Hz";
        return false;
      }
      (name[0] == 'g' ? set.gyro_bandwidth_hz : set.accel_bandwidth_hz) = hz;
    } else if (name == "decimate") {
      std::uint32_t n = 0;
      if (!full_parse(value, n) || n < 1 || n > codec::kMaxDecimate) {
        err = "decimate: " + codec::quote(value) + " is not an integer from 1 to " + std::to_string(codec::kMaxDecimate);
        return false;
      }
      set.decimate = n;
    } else {
      err = "unknown setting " + codec::quote(name) + " (gyro-bandwidth, accel-bandwidth, decimate)";
      return false;
    }
  }
  return true;
}

}  // namespace

int cmd_set(int argc, char** argv) {
  po::options_description desc("options");
  std::string socket;
  std::vector<std::string> args;
  add_socket_option(desc, socket);
  po::options_description words;  // the SETTING VALUE pairs: the synopsis shows them
  words.add_options()("setting", po::value(&args));
  po::positional_options_description pos;
  pos.add("setting", -1);
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm, &pos, &words)) return *status;

  codec::SetCommand set;
  std::string err;
  if (!parse_settings(args, set, err)) return fail(kCmd, err, kExitUsage);
  try {
    DaemonClient client(kCmd, socket);
    const std::string line = client.request(set_command(set), "SET");
    if (std::string e = error_message(line); !e.empty()) {
      // The daemon checks the peer's credentials (SO_PEERCRED) and says
      // "permission denied: ..."; anything else it refuses is the value.
      const bool denied = e.rfind("permission denied", 0) == 0;
      return fail(kCmd, "imufused refused: " + e, denied ? kExitNoPerm : kExitUsage);
    }
    codec::FilterSettings now;
    if (!parse_set_reply(line, now, err)) return fail(kCmd, err, kExitProtocol);
    std::printf("gyro bandwidth %g Hz, accel bandwidth %g Hz, decimate %u\n", now.gyro_bandwidth_hz,
                now.accel_bandwidth_hz, now.decimate);
    return kExitOk;
  } catch (const ClientError& e) {
    return fail(kCmd, e.what(), e.status());
  }
}

}  // namespace imufuse::tools
