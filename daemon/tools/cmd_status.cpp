// imufuse status: what the daemon is doing, for people or (--json) scripts.
#include <cstdio>
#include <map>
#include <string>

#include "cli_options.hpp"
#include "client_messages.hpp"
#include "commands.hpp"
#include "daemon_client.hpp"

namespace imufuse::tools {
namespace {

constexpr const char* kCmd = "status";

constexpr const char* kSynopsis =
    "imufuse status [--json] [--socket PATH]\n\n"
    "Shows the daemon's backend, the measured rate of the fused stream, samples,\n"
    "overruns, the period jitter of the acquisition thread and the latency of its\n"
    "samples (over the daemon's life, then over the last seconds), clients and the samples\n"
    "dropped for slow ones, the filter settings, and each sensor's health (ok, suspect,\n"
    "excluded or recovering, and why) and counters.\n"
    "--json prints the daemon's STATUS message as it is (docs/protocol.md).";

double us(std::int64_t ns) { return static_cast<double>(ns) / 1000.0; }

// The lifetime figures above keep an old bad minute; these are the last seconds.
void print_recent(const codec::StatusReport& r) {
  if (!r.recent_known) {
    std::printf("  recent      n/a (this imufused predates protocol 1.2)\n");
    return;
  }
  auto line = [&](const char* what, const codec::Percentiles& p, const char* of, const char* none) {
    std::printf("    %-8s  ", what);
    if (p.count == 0)
      std::printf("%s in the last %.1f s\n", none, p.seconds);
    else
      std::printf("p50 %.1f µs, p99 %.1f µs, max %.1f µs over %llu %s in the last %.1f s\n", us(p.p50_ns),
                  us(p.p99_ns), us(p.max_ns), static_cast<unsigned long long>(p.count), of, p.seconds);
  };
  std::printf("  recent\n");
  line("jitter", r.recent_jitter, "cycles", "no cycle (is acquisition stalled?)");
  line("latency", r.recent_latency, "samples", "no sample sent");
}

void print_report(const DaemonClient& client, const codec::StatusReport& r) {
  std::size_t in_use = 0;
  for (const auto& s : r.sensors) in_use += s.in_use;
  std::printf("imufused %s on %s\n", client.version().release.c_str(), client.socket_path().c_str());
  std::printf("  backend     %s\n", r.backend.c_str());
  // The daemon measures its rate over whole seconds: 0 in the first one is no stall.
  if (r.rate_hz == 0 && r.uptime_s < 1.5)
    std::printf("  rate        not measured yet (daemon started %.1f s ago)\n", r.uptime_s);
  else
    std::printf("  rate        %.2f Hz\n", r.rate_hz);
  std::printf("  uptime      %.1f s\n", r.uptime_s);
  std::printf("  samples     %llu\n", static_cast<unsigned long long>(r.samples));
  std::printf("  overruns    %llu\n", static_cast<unsigned long long>(r.overruns));
  std::printf("  jitter      p50 %.1f µs, p99 %.1f µs, max %.1f µs (since start)\n", us(r.jitter_p50_ns),
              us(r.jitter_p99_ns), us(r.jitter_max_ns));
  if (r.latency_known)
    std::printf(
        "  latency     p50 %.1f µs, p99 %.1f µs, max %.1f µs (since start; sample time to written to the clients)\n",
        us(r.latency_p50_ns), us(r.latency_p99_ns), us(r.latency_max_ns));
  else
    std::printf("  latency     n/a (this imufused predates protocol 1.1 and does not measure it)\n");
  print_recent(r);
  std::printf("  clients     %u\n", r.clients);
  std::printf("  dropped     %llu samples (for slow clients, all clients)\n",
              static_cast<unsigned long long>(r.dropped));
  std::printf("  bandwidth   gyro %g Hz, accel %g Hz\n", r.settings.gyro_bandwidth_hz, r.settings.accel_bandwidth_hz);
  std::printf("  decimate    %u\n", r.settings.decimate);
  const auto counters = [](const char* label, const std::map<std::string, std::uint64_t>& c) {
    if (c.empty()) return;
    std::printf("  %-11s", label);
    const char* sep = " ";
    for (const auto& [name, value] : c) {
      std::printf("%s%s %llu", sep, name.c_str(), static_cast<unsigned long long>(value));
      sep = ", ";
    }
    std::printf("\n");
  };
  counters("link", r.link);  // backend serial
  counters("dds", r.dds);    // [dds] enabled
  std::printf("  sensors     %zu, %zu in use\n", r.sensors.size(), in_use);
  for (const auto& s : r.sensors) {
    std::printf("    %d  %-8s  %-7s", s.index, s.model.c_str(), s.in_use ? "in use" : "unused");
    if (s.health_known)
      std::printf("  %-10s %-12s", s.health.c_str(), s.reason == "none" ? "" : s.reason.c_str());
    const char* sep = "  ";
    for (const auto& [name, value] : s.counters) {
      std::printf("%s%s %llu", sep, name.c_str(), static_cast<unsigned long long>(value));
      sep = ", ";
    }
    std::printf("\n");
    // The health counters that are not zero: what took this sensor out, and how often.
    std::string health;
    for (const auto& [name, value] : s.health_counters)
      if (value) health += (health.empty() ? "" : ", ") + name + " " + std::to_string(value);
    if (!health.empty()) std::printf("       health: %s\n", health.c_str());
  }
}

}  // namespace

int cmd_status(int argc, char** argv) {
  po::options_description desc("options");
  std::string socket;
  bool json = false;
  desc.add_options()("json", po::bool_switch(&json), "print the daemon's STATUS line as it is");
  add_socket_option(desc, socket);
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;

  try {
    DaemonClient client(kCmd, socket);
    const std::string line = client.request(kStatusCommand, "STATUS");
    if (std::string e = error_message(line); !e.empty()) return fail(kCmd, "imufused: " + e, kExitProtocol);
    if (json) {
      std::printf("%s\n", line.c_str());
      return kExitOk;
    }
    codec::StatusReport r;
    std::string err;
    if (!parse_status(line, r, err)) return fail(kCmd, err, kExitProtocol);
    print_report(client, r);
    return kExitOk;
  } catch (const ClientError& e) {
    return fail(kCmd, e.what(), e.status());
  }
}

}  // namespace imufuse::tools
