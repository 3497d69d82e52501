// imufuse simulate (SPEC §5): raw per-sensor samples of a simulated array and
// the truth, as CSV.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "atomic_output.hpp"
#include "cli_options.hpp"
#include "commands.hpp"
#include "csv.hpp"
#include "fault_spec.hpp"
#include "imufuse/fusion/array_simulator.hpp"
#include "noise_file.hpp"
#include "quote.hpp"
#include "raw_layout.hpp"
#include "stream_output.hpp"
#include "text_fields.hpp"

namespace imufuse::tools {
namespace {

using codec::quote;
using fusion::Fault;
using fusion::kChannels;
using fusion::MotionProfile;

constexpr const char* kCmd = "simulate";
constexpr const char* kSynopsis =
    "imufuse simulate -o FILE [--sensors 4] [--rate 200] [--seconds S] [--seed N]\n"
    "         [--profile static|constant:DEG_S[:AXIS]|oscillate:AMP_DEG_S:PERIOD_S[:sine|square]]\n"
    "         [--noise paper|FILE.toml] [--correlation RHO] [--fault IDX:KIND@T_S ...] [--force]\n\n"
    "Writes the raw samples of a simulated IMU array and the truth as CSV: t, then\n"
    "gyro{i}_{x,y,z} (rad/s), accel{i}_{x,y,z} (m/s^2), temp{i} (degC) per sensor,\n"
    "then true_gyro_{x,y,z} and true_accel_{x,y,z}. A dead sensor's cells are empty.\n"
    "Full scale +-2000 deg/s and +-4 g, 16-bit counts; gravity on +z.\n"
    "  --profile  AXIS is x, y or z (default z); oscillate defaults to sine.\n"
    "  --noise    paper: white noise of the paper's Table 1 (sensors cycled beyond 4);\n"
    "             FILE.toml: see docs/noise-file.md.\n"
    "  --fault    KIND: dead | stuck | bias:VALUE[:CH] (a step, SI units, on every\n"
    "             channel or on CH) | step:VALUE:CH (the same on one channel) |\n"
    "             ramp:RATE[:CH] (RATE x (t - T_S), SI units per second) |\n"
    "             noise:FACTOR[:CH] (white noise x FACTOR), from T_S seconds on; CH is\n"
    "             gyro_x .. accel_z; sensors count from 0.\n"
    "  --force    write even an output estimated above the size limit below.\n"
    "The file appears only once it is complete: it is written under a temporary\n"
    "name, which an error or Ctrl-C removes.";

constexpr double kDeg = std::numbers::pi / 180.0;
// Below this many samples the run takes about a second: no progress report.
constexpr std::uint64_t kProgressMinSamples = 1'000'000;
constexpr std::size_t kFlushBytes = 1 << 20;
// Above this estimated size the output needs --force: a slip such as
// --seconds 1e12 would otherwise write until the disk is full.
constexpr double kMaxOutputBytes = 10.0 * (1ull << 30);
// Rows simulated to measure the size of one.
constexpr std::uint64_t kEstimateRows = 100;

using codec::parse_finite;
using codec::split_fields;

template <typename Int>
bool parse_integer(std::string_view s, Int& v) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && ec == std::errc() && p == s.data() + s.size();
}

std::optional<MotionProfile> parse_profile(const std::string& text, std::string* err) {
  const std::vector<std::string_view> f = split_fields(text, ':');
  MotionProfile p;
  *err = "bad --profile " + quote(text) +
         ": expected static, constant:DEG_S[:x|y|z] or oscillate:AMP_DEG_S:PERIOD_S[:sine|square]";
  auto axis = [&](std::string_view a) {
    if (a.size() != 1 || a[0] < 'x' || a[0] > 'z') return false;
    p.axis = a[0] - 'x';
    return true;
  };
  if (f[0] == "static" && f.size() == 1) return p;
  if (f[0] == "constant" && (f.size() == 2 || f.size() == 3)) {
    p.kind = MotionProfile::Kind::Constant;
    if (!parse_finite(f[1], p.rate) || (f.size() == 3 && !axis(f[2]))) return std::nullopt;
    p.rate *= kDeg;
    return p;
  }
  if (f[0] == "oscillate" && (f.size() == 3 || f.size() == 4)) {
    p.kind = MotionProfile::Kind::Oscillate;
    if (!parse_finite(f[1], p.amplitude) || !parse_finite(f[2], p.period_s)) return std::nullopt;
    p.amplitude *= kDeg;
    if (!(p.period_s > 0)) {
      *err = "bad --profile " + quote(text) + ": the period must be > 0";
      return std::nullopt;
    }
    if (f.size() == 4) {
      if (f[3] != "sine" && f[3] != "square") return std::nullopt;
      p.square = f[3] == "square";
    }
    return p;
  }
  return std::nullopt;
}

std::vector<std::string> column_names(int n) {
  std::vector<std::string> names{"t"};
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < kChannels; ++c) names.push_back(sensor_channel_name(i, c));
    names.push_back("temp" + std::to_string(i));
  }
  for (int c = 0; c < kChannels; ++c) names.push_back("true_" + channel_name(c));
  return names;
}

// A percentage on stderr: redrawn in place on a terminal, a line every 10 %
// into a log; nothing at all for short runs.
class Progress {
 public:
  explicit Progress(std::uint64_t total)
      : total_(total), enabled_(total >= kProgressMinSamples), tty_(isatty(STDERR_FILENO) == 1) {}

  void update(std::uint64_t done) {
    if (!enabled_) return;
    const int percent = static_cast<int>(done * 100 / total_);
    const int step = tty_ ? 1 : 10;
    if (percent < last_ + step) return;
    last_ = percent - percent % step;
    if (tty_)
      std::fprintf(stderr, "\rimufuse simulate: %3d%%%s", percent, percent == 100 ? "\n" : "");
    else
      std::fprintf(stderr, "imufuse simulate: %d%% (%llu of %llu samples)\n", percent,
                   static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_));
  }

 private:
  std::uint64_t total_;
  bool enabled_;
  bool tty_;
  int last_ = 0;
};

struct Options {
  std::string output;
  int sensors = 4;
  bool sensors_given = false;
  double rate = 200;
  double seconds = 60;
  std::string seed = "1";
  std::string profile = "static";
  std::string noise = "paper";
  std::optional<double> correlation;
  std::vector<std::string> faults;
  bool force = false;
};

// Sensor models from --noise, cycled to n sensors. Returns an exit status on error.
std::optional<int> noise_models(const Options& o, fusion::SimulatorConfig& cfg, int& n) {
  std::vector<fusion::SensorModel> models;
  if (o.noise == "paper") {
    models = fusion::paper_table1_sensors();
  } else {
    std::ifstream in(o.noise, std::ios::binary);
    if (!in) return fail(kCmd, "cannot read '" + o.noise + "': " + std::strerror(errno), kExitNoInput);
    std::ostringstream text;
    text << in.rdbuf();
    std::string err;
    std::optional<NoiseFile> file = parse_noise_file(text.str(), o.noise, &err);
    if (!file) return fail(kCmd, err, kExitConfig);
    models = file->sensors;
    const bool has_covariance =
        std::any_of(file->covariance.begin(), file->covariance.end(), [](auto& c) { return !c.empty(); });
    if (!o.sensors_given) n = static_cast<int>(models.size());
    if (has_covariance && n != static_cast<int>(models.size()))
      return fail(kCmd,
                  "--sensors " + std::to_string(n) + " does not match the " +
                      std::to_string(models.size()) + " sensors of the covariance in " + o.noise,
                  kExitUsage);
    cfg.white_covariance = file->covariance;
    if (file->correlation) cfg.correlation = *file->correlation;
    if (file->bias_instability_tau_s) cfg.bias_instability_tau_s = *file->bias_instability_tau_s;
  }
  for (int i = 0; i < n; ++i) cfg.sensors.push_back(models[i % models.size()]);
  return std::nullopt;
}

// Everything but the output file, checked. Returns an exit status on error.
std::optional<int> build_config(const Options& o, fusion::SimulatorConfig& cfg, std::uint64_t& samples) {
  int n = o.sensors;
  if (n < 1 || n > fusion::kMaxSensors)
    return fail(kCmd, "--sensors must be 1.." + std::to_string(fusion::kMaxSensors), kExitUsage);
  if (!(o.rate > 0) || !std::isfinite(o.rate)) return fail(kCmd, "--rate must be > 0", kExitUsage);
  if (!(o.seconds > 0) || !std::isfinite(o.seconds))
    return fail(kCmd, "--seconds must be > 0", kExitUsage);
  const double count = std::ceil(o.rate * o.seconds - 1e-9);
  if (!(count >= 1)) return fail(kCmd, "--rate x --seconds gives no sample", kExitUsage);
  if (count > 9e15) return fail(kCmd, "--rate x --seconds is too many samples", kExitUsage);
  samples = static_cast<std::uint64_t>(count);
  if (!parse_integer(o.seed, cfg.seed))
    return fail(kCmd, "bad --seed " + quote(o.seed) + ": expected an unsigned 64-bit integer", kExitUsage);
  cfg.rate_hz = o.rate;
  std::string err;
  std::optional<MotionProfile> profile = parse_profile(o.profile, &err);
  if (!profile) return fail(kCmd, err, kExitUsage);
  cfg.profile = *profile;
  if (std::optional<int> status = noise_models(o, cfg, n)) return status;
  if (o.correlation) cfg.correlation = *o.correlation;
  // Equal correlation between n sensors is a covariance only down to -1/(n-1).
  const double rho_min = n > 1 ? -1.0 / (n - 1) : -1.0;
  if (!(cfg.correlation >= rho_min - 1e-12 && cfg.correlation <= 1)) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "correlation %g is not possible for %d sensors (it must be in [%.4g, 1])",
                  cfg.correlation, n, rho_min);
    return fail(kCmd, msg, kExitUsage);
  }
  for (const std::string& f : o.faults) {
    std::optional<Fault> fault = codec::parse_fault(f, n, &err);
    if (!fault) return fail(kCmd, "bad --fault " + quote(f) + ": " + err, kExitUsage);
    cfg.faults.push_back(*fault);
  }
  if (const char* why = fusion::ArraySimulator::config_error(cfg))
    return o.noise == "paper" ? fail(kCmd, why, kExitUsage) : fail(kCmd, o.noise + ": " + why, kExitConfig);
  return std::nullopt;
}

void append_row(const fusion::ArraySample& s, const fusion::Truth& truth, std::vector<double>& row,
                std::string& buf) {
  std::size_t k = 0;
  row[k++] = static_cast<double>(s.t_ns) / 1e9;
  for (int i = 0; i < s.n_sensors; ++i) {
    const fusion::SensorSample& x = s.sensor[i];
    for (int c = 0; c < kChannels; ++c) row[k++] = x.has(c) ? x.channel(c) : fusion::kNaN;
    row[k++] = x.temp_valid ? x.temp : fusion::kNaN;
  }
  for (double v : truth.gyro) row[k++] = v;
  for (double v : truth.accel) row[k++] = v;
  codec::csv_format_row(row, buf);
}

// The size of the whole output: the first rows simulated for real, scaled
// to the run, plus the digits the time stamp gains by the last row.
double estimate_bytes(const fusion::SimulatorConfig& cfg, std::uint64_t samples) {
  const int n = static_cast<int>(cfg.sensors.size());
  std::string buf;
  codec::csv_format_header(column_names(n), buf);
  const std::size_t header = buf.size();
  std::vector<double> row(1 + 7 * n + kChannels);
  fusion::ArraySimulator sim(cfg);
  fusion::ArraySample sample;
  fusion::Truth truth;
  const std::uint64_t rows = std::min(samples, kEstimateRows);
  for (std::uint64_t k = 0; k < rows; ++k) {
    sim.next(sample, truth);
    append_row(sample, truth, row, buf);
  }
  auto digits = [](double t) {
    char s[32];
    return static_cast<double>(std::to_chars(s, s + sizeof s, t).ptr - s);
  };
  const double per_row = static_cast<double>(buf.size() - header) / static_cast<double>(rows) +
                         std::max(0.0, digits(static_cast<double>(samples - 1) / cfg.rate_hz) -
                                           digits(static_cast<double>(rows - 1) / cfg.rate_hz));
  return static_cast<double>(header) + per_row * static_cast<double>(samples);
}

std::string gib(double bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g GiB", bytes / (1ull << 30));
  return buf;
}

// Streams the CSV out in large writes. A file is written through
// AtomicOutput: complete, or not there at all.
int write_csv(const Options& o, const fusion::SimulatorConfig& cfg, std::uint64_t samples) {
  const bool to_stdout = o.output == "-";
  AtomicOutput file;
  if (!to_stdout && !file.open(o.output)) return fail(kCmd, file.error(), kExitCantCreate);
  auto put = [&](std::string_view bytes) { return to_stdout ? write_all(STDOUT_FILENO, bytes) : file.write(bytes); };
  const int n = static_cast<int>(cfg.sensors.size());
  std::string buf;
  buf.reserve(kFlushBytes + 4096);
  codec::csv_format_header(column_names(n), buf);
  std::vector<double> row(1 + 7 * n + kChannels);
  fusion::ArraySimulator sim(cfg);
  fusion::ArraySample sample;
  fusion::Truth truth;
  Progress progress(samples);
  bool ok = true;
  for (std::uint64_t k = 0; k < samples && ok; ++k) {
    sim.next(sample, truth);
    append_row(sample, truth, row, buf);
    if (buf.size() >= kFlushBytes) {
      ok = put(buf);
      buf.clear();
      progress.update(k + 1);
    }
  }
  ok = ok && put(buf);
  if (ok) progress.update(samples);
  ok = ok && (to_stdout || file.commit());
  if (!ok)
    return fail(kCmd, to_stdout ? std::string("write error on stdout: ") + std::strerror(errno) : file.error(),
                kExitCantCreate);
  return kExitOk;
}

}  // namespace

int cmd_simulate(int argc, char** argv) {
  Options o;
  po::options_description desc("options");
  desc.add_options()
      ("output,o", po::value<std::string>(&o.output)->required(), "output CSV file ('-' for stdout)")
      ("sensors", po::value<int>(&o.sensors)->default_value(4), "number of sensors, 1..8")
      ("rate", po::value<double>(&o.rate)->default_value(200), "sampling rate, Hz")
      ("seconds", po::value<double>(&o.seconds)->default_value(60), "duration, s")
      ("seed", po::value<std::string>(&o.seed)->default_value("1"), "random seed (same seed, same output)")
      ("profile", po::value<std::string>(&o.profile)->default_value("static"),
       "static | constant:DEG_S[:AXIS] | oscillate:AMP_DEG_S:PERIOD_S[:sine|square]")
      ("noise", po::value<std::string>(&o.noise)->default_value("paper"), "paper | FILE.toml")
      ("correlation", po::value<double>(), "white-noise correlation between every pair of sensors")
      ("fault", po::value<std::vector<std::string>>(&o.faults)->composing()->multitoken(),
       "IDX:KIND@T_S, KIND dead|stuck|bias:V[:CH]|step:V:CH|ramp:RATE[:CH]|noise:FACTOR[:CH] (may repeat)")
      ("force", po::bool_switch(&o.force),
       ("write even an output estimated above " + gib(kMaxOutputBytes) + " (refused by default)").c_str());
  po::variables_map vm;
  if (std::optional<int> status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;
  o.sensors_given = !vm["sensors"].defaulted();
  if (vm.count("correlation")) o.correlation = vm["correlation"].as<double>();
  fusion::SimulatorConfig cfg;
  std::uint64_t samples = 0;
  if (std::optional<int> status = build_config(o, cfg, samples)) return *status;
  if (const double bytes = estimate_bytes(cfg, samples); bytes > kMaxOutputBytes && !o.force)
    return fail(kCmd,
                "the output would be about " + gib(bytes) + " (" + std::to_string(samples) +
                    " samples); that is above the " + gib(kMaxOutputBytes) +
                    " limit: check --seconds and --rate, or give --force to write it anyway",
                kExitUsage);
  return write_csv(o, cfg, samples);
}

}  // namespace imufuse::tools
