// imufused [--config PATH] [--simulate] [--socket PATH] [--mirror DIR]
//          [--rate HZ] [--check-config] [--allow-root] [--standby-on-error] [--verbose]
#include <boost/program_options.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "daemon.hpp"
#include "sample_publisher.hpp"
#include "daemon_config.hpp"
#include "log.hpp"
#include "standby.hpp"

namespace po = boost::program_options;
using namespace imufuse;

namespace {

constexpr int kExitUsage = 64;
constexpr int kExitSoftware = 70;
constexpr int kExitConfig = 78;

}  // namespace

int main(int argc, char** argv) {
  po::options_description desc(
      "usage: imufused [--config PATH] [--simulate] [--socket PATH] [--mirror DIR]\n"
      "                [--rate HZ] [--check-config] [--allow-root] [--standby-on-error]\n"
      "                [--verbose]\n\n"
      "The imufuse daemon: reads the IMU array in a real-time thread, fuses it into\n"
      "one virtual IMU and serves it on a Unix socket (protocol v1, docs/protocol.md)\n"
      "and an IIO-style mirror. Without --config it reads " +
      std::string(config::kDefaultPath) +
      ";\n--simulate runs on the simulated array with the paper's noise and needs no\n"
      "hardware and no config file.\n\noptions");
  std::string config_path, socket_path, mirror_path;
  double rate = 0;
  desc.add_options()
      ("config", po::value(&config_path), "configuration file (TOML)")
      ("simulate", "use the simulated array (backend = \"sim\"); with no --config, the embedded default")
      ("socket", po::value(&socket_path), "socket path, overriding socket.path")
      ("mirror", po::value(&mirror_path), "IIO mirror directory, overriding mirror.path")
      ("rate", po::value(&rate), "sample rate in Hz, overriding acquisition.rate")
      ("check-config", "validate the configuration and exit (0 valid, 78 not)")
      ("allow-root", "as root, keep running as root; without it root becomes daemon.user once the devices "
                     "are open, or the daemon exits 78 when there is no such user")
      ("standby-on-error", "when the daemon cannot start (exit 78), stay up without sensors instead: "
                           "every client is told why and what to fix, and SIGHUP starts again (the unit's "
                           "way, so that an unconfigured board is not a failed service)")
      ("verbose,v", "debug messages")
      ("version", "print the version and exit")
      ("help,h", "show this help and exit");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, desc), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::fprintf(stderr, "imufused: %s (try 'imufused --help')\n", e.what());
    return kExitUsage;
  }
  if (vm.count("help")) {
    std::cout << desc << "\n";
    return 0;
  }
  if (vm.count("version")) {
    std::printf("imufused %s (%s)\n", IMUFUSE_VERSION,
                daemon::dds_available() ? "with the DDS publisher" : "without the DDS publisher");
    return 0;
  }
  daemon::log_set_verbose(vm.count("verbose") > 0);
  if (vm.count("rate") && !(rate >= 1 && rate <= 8000)) {
    std::fprintf(stderr, "imufused: --rate must be in [1, 8000] Hz\n");
    return kExitUsage;
  }

  const bool simulate = vm.count("simulate") > 0;
  const bool standby = vm.count("standby-on-error") > 0;
  config::DaemonConfig cfg;
  daemon::DaemonOptions opts;
  // What a standby daemon needs of the config, kept before the config moves
  // into the Daemon: the socket to answer on, how many sensors there are.
  daemon::StandbyOptions standby_opts;
  for (int i = 0; i < argc; ++i) standby_opts.argv.emplace_back(argv[i]);
  if (vm.count("socket")) standby_opts.socket.path = socket_path;
  const std::string shown_path = vm.count("config") ? config_path : std::string(config::kDefaultPath);
  // A start-up error: exit 78, or with --standby-on-error stay up and say why.
  auto fail = [&](const std::string& what) -> int {
    std::fprintf(stderr, "<3>imufused: %s\n", what.c_str());
    if (!standby) return kExitConfig;
    standby_opts.reason = daemon::standby_message(what, shown_path);
    try {
      daemon::Standby s(std::move(standby_opts));
      return s.run();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "<3>imufused: standby: %s\n", e.what());
      return kExitConfig;
    }
  };
  try {
    // Checked first, so that a standby daemon has it whatever else fails.
    standby_opts.activated_fd = opts.activated_fd = daemon::activation_socket();
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "<3>imufused: %s\n", e.what());
    return kExitConfig;
  }
  try {
    if (vm.count("config")) {
      cfg = config::load_config_file(config_path);
      opts.config_path = config_path;
    } else if (simulate) {
      cfg = config::simulated_default();
    } else {
      cfg = config::load_config_file(config::kDefaultPath);
      opts.config_path = config::kDefaultPath;
    }
    if (simulate && cfg.backend != config::Backend::Sim) {
      // Keep the file's fusion settings, but the sensors become simulated ones.
      config::DaemonConfig sim = config::simulated_default();
      sim.fusion = cfg.fusion;
      sim.realtime = cfg.realtime;
      sim.socket = cfg.socket;
      sim.mirror = cfg.mirror;
      sim.daemon = cfg.daemon;
      sim.rate_hz = cfg.rate_hz;
      sim.source = cfg.source;
      sim.positions = cfg.positions;
      cfg = std::move(sim);
    }
    if (vm.count("rate")) cfg.rate_hz = rate;
    standby_opts.socket = cfg.socket;
    if (vm.count("socket")) standby_opts.socket.path = socket_path;
    standby_opts.sensors = static_cast<int>(cfg.sensors.size());
    // Noise densities present, ranges consistent, and what the pipeline
    // itself would refuse at the rate in effect (--rate included).
    config::check_pipeline(cfg);
    // What this machine must have (the groups): the same check for
    // --check-config and for a start (which logs the warnings once it runs).
    opts.config_warnings = config::check_on_host(cfg);
    // A [dds] this build cannot publish: refused before anything starts.
    if (cfg.dds.enabled && !daemon::dds_available()) (void)daemon::make_dds_publisher(cfg.dds, {}, {});
  } catch (const config::ConfigError& e) {
    if (vm.count("check-config")) {
      std::fprintf(stderr, "<3>imufused: %s\n", e.what());
      return kExitConfig;
    }
    return fail(e.what());
  }
  if (vm.count("check-config")) {
    for (const std::string& w : opts.config_warnings) std::fprintf(stderr, "<4>imufused: %s\n", w.c_str());
    std::printf("%s: ok (%s backend, %zu sensor%s, %g Hz)\n", cfg.source.c_str(), config::backend_name(cfg.backend),
                cfg.sensors.size(), cfg.sensors.size() == 1 ? "" : "s", cfg.rate_hz);
    return 0;
  }
  if (vm.count("socket")) opts.socket_path = socket_path;
  if (vm.count("mirror")) opts.mirror_path = mirror_path;
  if (vm.count("rate")) opts.rate_hz = rate;
  try {
    // Before anything is opened: a root that could not drop must not start.
    opts.privileges = daemon::privileges_plan(cfg, vm.count("allow-root") > 0);
    daemon::Daemon d(std::move(cfg), std::move(opts));
    return d.run();
  } catch (const config::ConfigError& e) {
    return fail(e.what());
  } catch (const std::runtime_error& e) {
    // Hardware and start-up failures name the config key: exit 78 so that
    // systemd does not restart into the same failure (RestartPreventExitStatus).
    // The Daemon is gone by now, and with it its copy of systemd's socket.
    return fail(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "<3>imufused: %s\n", e.what());
    return kExitSoftware;
  }
}
