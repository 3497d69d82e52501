// imufuse fuse: a raw recording through the same Pipeline the daemon runs.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>

#include "atomic_output.hpp"
#include "cli_options.hpp"
#include "commands.hpp"
#include "csv.hpp"
#include "daemon_config.hpp"
#include "imufuse/fusion/noise_estimate.hpp"
#include "imufuse/fusion/pipeline.hpp"
#include "number_list.hpp"
#include "quote.hpp"
#include "raw_layout.hpp"
#include "time_column.hpp"

namespace imufuse::tools {
namespace {

using fusion::kAxes;
using fusion::kChannels;

constexpr const char* kSynopsis =
    "imufuse fuse -i RAW.csv -o FUSED.csv --rate HZ [--config FILE]\n"
    "         [--gyro-noise-density N1,N2,...] [--accel-noise-density N1,N2,...]\n"
    "         [--gyro-bandwidth HZ | --gyro-process-noise Q]\n"
    "         [--accel-bandwidth HZ | --accel-process-noise Q]\n"
    "         [--discretization exact|paper] [--method kf|average|average-lowpass]\n\n"
    "Fuses the per-sensor samples of a raw recording (the CSV that `imufuse simulate`\n"
    "and `imufuse record --raw` write) into one virtual IMU. Output columns: t, the\n"
    "fused gyro_{x,y,z} and accel_{x,y,z} present in the input, used (bitmask of the\n"
    "sensors that contributed), and any true_* columns copied through. Without noise\n"
    "densities (options or --config) each sensor's is estimated from the data.";

// The rules on the input, from where they live.
std::string help_text() {
  char tolerance[16];
  std::snprintf(tolerance, sizeof tolerance, "%g %%", 100 * kRateTolerance);
  return std::string(kSynopsis) +
         "\nEvery row needs a t that increases, and --rate must agree with the median\n"
         "spacing of t (within " + tolerance + ") over the rows read first; a row may have at most\n" +
         std::to_string(codec::kMaxColumns) + " columns. FUSED.csv appears only once it is complete.";
}

// Rows kept in memory for the noise estimate: up to a minute of data.
std::size_t estimate_rows(double rate) { return static_cast<std::size_t>(std::max(2000.0, 60 * rate)); }

struct Options {
  std::string in, out, config;
  double rate = 0;
  std::vector<double> gyro_nd, accel_nd;
  std::optional<fusion::FilterTuning> gyro, accel;
  std::optional<fusion::Method> method;
  std::optional<fusion::Discretization> disc;
};

std::optional<fusion::FilterTuning> tuning_option(const po::variables_map& vm, const std::string& type,
                                                  double rate_hz) {
  const std::string bw = type + "-bandwidth", q = type + "-process-noise";
  if (vm.count(bw) && vm.count(q)) throw std::invalid_argument("give --" + bw + " or --" + q + ", not both");
  if (vm.count(bw)) {
    double v = vm[bw].as<double>();
    if (const char* why = fusion::bandwidth_error(v, rate_hz))
      throw std::invalid_argument("--" + bw + " " + why + " (--rate " + std::to_string(rate_hz) + " Hz)");
    return fusion::FilterTuning{fusion::FilterTuning::By::Bandwidth, v};
  }
  if (vm.count(q)) {
    double v = vm[q].as<double>();
    if (!(v > 0)) throw std::invalid_argument("--" + q + " must be positive");
    return fusion::FilterTuning{fusion::FilterTuning::By::ProcessNoise, v};
  }
  return std::nullopt;
}

// Noise densities per sensor: one value for all, or one per sensor.
bool expand_per_sensor(const std::vector<double>& v, int n, const char* what, std::vector<double>& out,
                       std::string* err) {
  if (v.empty()) return true;
  if (v.size() != 1 && v.size() != static_cast<std::size_t>(n)) {
    *err = std::string("--") + what + ": " + std::to_string(v.size()) + " values for " + std::to_string(n) +
           " sensors (give one, or one per sensor)";
    return false;
  }
  for (double x : v)
    if (!(x > 0)) {
      *err = std::string("--") + what + ": values must be positive";
      return false;
    }
  out.assign(static_cast<std::size_t>(n), v[0]);
  if (v.size() > 1) out = v;
  return true;
}

}  // namespace

int cmd_fuse(int argc, char** argv) {
  const char* cmd = "fuse";
  po::options_description desc("options");
  std::string gyro_nd, accel_nd, method, disc;
  Options o;
  desc.add_options()
      ("input,i", po::value(&o.in)->required(), "raw recording (CSV)")
      ("output,o", po::value(&o.out)->required(), "fused output (CSV)")
      ("rate", po::value(&o.rate)->required(), "sample rate, Hz")
      ("config", po::value(&o.config), "imufused.conf: sensors' noise, calibration, fusion settings")
      ("gyro-noise-density", po::value(&gyro_nd), "rad/s/sqrt(Hz): one value, or one per sensor")
      ("accel-noise-density", po::value(&accel_nd), "m/s^2/sqrt(Hz): one value, or one per sensor")
      ("gyro-bandwidth", po::value<double>(), "gyro filter bandwidth, Hz (default 10)")
      ("gyro-process-noise", po::value<double>(), "gyro process noise Q, rad^2/s^3 (instead of the bandwidth)")
      ("accel-bandwidth", po::value<double>(), "accel filter bandwidth, Hz (default 10)")
      ("accel-process-noise", po::value<double>(), "accel process noise Q, m^2/s^5 (instead of the bandwidth)")
      ("discretization", po::value(&disc), "exact (default) | paper")
      ("method", po::value(&method), "kf (default) | average | average-lowpass");
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, help_text(), desc, vm)) return *status;

  try {
    if (!(o.rate > 0) || !std::isfinite(o.rate)) return fail(cmd, "--rate must be positive", kExitUsage);
    o.gyro = tuning_option(vm, "gyro", o.rate);
    o.accel = tuning_option(vm, "accel", o.rate);
    if (!parse_number_list(gyro_nd, o.gyro_nd)) return fail(cmd, "--gyro-noise-density: expected N1,N2,...", kExitUsage);
    if (!parse_number_list(accel_nd, o.accel_nd)) return fail(cmd, "--accel-noise-density: expected N1,N2,...", kExitUsage);
    if (vm.count("method")) {
      if (method == "kf") o.method = fusion::Method::Kf;
      else if (method == "average") o.method = fusion::Method::Average;
      else if (method == "average-lowpass") o.method = fusion::Method::AverageLowpass;
      else return fail(cmd, "--method: " + codec::quote(method) + " is not kf, average or average-lowpass", kExitUsage);
    }
    if (vm.count("discretization")) {
      if (disc == "exact") o.disc = fusion::Discretization::Exact;
      else if (disc == "paper") o.disc = fusion::Discretization::Paper;
      else return fail(cmd, "--discretization: " + codec::quote(disc) + " is not exact or paper", kExitUsage);
    }
  } catch (const std::invalid_argument& e) {
    return fail(cmd, e.what(), kExitUsage);
  }

  std::ifstream in(o.in, std::ios::binary);
  if (!in) return fail(cmd, o.in + ": cannot open: " + std::strerror(errno), kExitNoInput);
  std::string err;
  auto reader = codec::CsvReader::open(in, o.in, &err);
  if (!reader) return fail(cmd, err, kExitData);
  RawLayout layout;
  if (!RawLayout::from_header(reader->header(), layout, &err)) return fail(cmd, o.in + ": " + err, kExitData);
  const int n = layout.n_sensors;

  config::DaemonConfig dc;
  try {
    if (!o.config.empty()) {
      dc = config::load_config_file(o.config);
      if (static_cast<int>(dc.sensors.size()) != n)
        return fail(cmd, o.config + ": " + std::to_string(dc.sensors.size()) + " [[sensor]] tables but " +
                             o.in + " has " + std::to_string(n) + " sensors", kExitConfig);
    } else {
      dc.sensors.assign(static_cast<std::size_t>(n), config::SensorConfig{});
    }
  } catch (const config::ConfigError& e) {
    return fail(cmd, e.what(), kExitConfig);
  }
  dc.rate_hz = o.rate;
  if (o.method) dc.fusion.method = *o.method;
  if (o.disc) dc.fusion.discretization = *o.disc;
  if (o.gyro) dc.fusion.gyro = *o.gyro;
  if (o.accel) dc.fusion.accel = *o.accel;
  std::vector<double> g_nd, a_nd;
  if (!expand_per_sensor(o.gyro_nd, n, "gyro-noise-density", g_nd, &err) ||
      !expand_per_sensor(o.accel_nd, n, "accel-noise-density", a_nd, &err))
    return fail(cmd, err, kExitUsage);
  for (int i = 0; i < n; ++i) {
    if (!g_nd.empty()) dc.sensors[i].gyro_noise_density.fill(g_nd[i]);
    if (!a_nd.empty()) dc.sensors[i].accel_noise_density.fill(a_nd[i]);
  }

  // Every row through here: the reader's checks, then t's (time_column.hpp).
  using Status = codec::CsvReader::Status;
  double last_t = fusion::kNaN;
  std::string row_error;
  auto next_row = [&](std::vector<double>& r) {
    const Status got = reader->next(r);
    if (got == Status::Error) row_error = reader->error();
    if (got != Status::Row || layout.t_col < 0) return got;
    const double t = r[static_cast<std::size_t>(layout.t_col)];
    if (const std::string why = time_step_error(last_t, t); !why.empty()) {
      row_error = o.in + ":" + std::to_string(reader->line_number()) +
                  (std::isnan(t) ? ":" + std::to_string(layout.t_col + 1) + " (t)" : "") + ": " + why;
      return Status::Error;
    }
    last_t = t;
    return Status::Row;
  };

  // Rows read ahead: they feed the noise estimate when one is needed, and
  // hold the spacing of t that --rate must agree with.
  std::vector<std::vector<double>> head;
  std::vector<double> row;
  Status st = Status::Row;
  const std::size_t ahead = estimate_rows(o.rate);
  while (head.size() < ahead && (st = next_row(row)) == Status::Row) head.push_back(row);
  if (st == Status::Error) return fail(cmd, row_error, kExitData);
  if (head.empty()) return fail(cmd, o.in + ": no samples (a header and no data rows)", kExitData);
  if (layout.t_col >= 0) {
    std::vector<double> t;
    for (const auto& r : head) t.push_back(r[static_cast<std::size_t>(layout.t_col)]);
    if (const std::string why = rate_disagreement(o.rate, median_spacing(t)); !why.empty())
      return fail(cmd, why + " in the first " + std::to_string(head.size()) + " rows of " + o.in, kExitUsage);
  }

  bool missing = false;
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < kAxes; ++a)
      missing |= (layout.channels >> a & 1u && !(dc.sensors[i].gyro_noise_density[a] > 0)) ||
                 (layout.channels >> (kAxes + a) & 1u && !(dc.sensors[i].accel_noise_density[a] > 0));
  std::vector<std::array<double, kChannels>> fallback(static_cast<std::size_t>(n));
  std::string used_note;
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < kChannels; ++c) {
      fallback[i][c] = 1.0;  // a channel absent from the input: never fused, any value will do
      if (!missing || layout.col[i][c] < 0) continue;
      std::vector<double> x;
      for (const auto& r : head) x.push_back(r[static_cast<std::size_t>(layout.col[i][c])]);
      const double sigma = fusion::estimate_white_sigma(x);
      if (!std::isfinite(sigma) || !(sigma > 0))
        return fail(cmd, "cannot estimate the noise of " + sensor_channel_name(i, c) +
                             " (too few or constant samples): give --gyro-noise-density/--accel-noise-density",
                    kExitData);
      fallback[i][c] = sigma / std::sqrt(o.rate);
    }
  fusion::PipelineConfig pc;
  try {
    pc = config::to_pipeline_config(dc, fallback);
  } catch (const config::ConfigError& e) {
    return fail(cmd, e.what(), kExitConfig);
  }
  if (o.config.empty()) {  // no ranges known: no rail check on a recording
    pc.gate.gyro_full_scale = 0;
    pc.gate.accel_full_scale = 0;
  }
  if (missing) {
    std::fprintf(stderr, "imufuse fuse: noise densities estimated from the first %zu samples:\n", head.size());
    for (int i = 0; i < n; ++i) {
      std::fprintf(stderr, "  sensor %d  gyro", i);
      for (int c = 0; c < kAxes; ++c)
        if (layout.col[i][c] >= 0) std::fprintf(stderr, " %.4g", pc.noise_density[i][c]);
      std::fprintf(stderr, " rad/s/sqrt(Hz)  accel");
      for (int c = kAxes; c < kChannels; ++c)
        if (layout.col[i][c] >= 0) std::fprintf(stderr, " %.4g", pc.noise_density[i][c]);
      std::fprintf(stderr, " m/s^2/sqrt(Hz)\n");
    }
  }
  fusion::Pipeline pipeline;
  if (auto e = pipeline.configure(pc); e != fusion::PipelineError::None)
    return fail(cmd, fusion::pipeline_error_string(e), kExitUsage);

  AtomicOutput out;
  if (!out.open(o.out)) return fail(cmd, out.error(), kExitCantCreate);
  std::vector<std::string> names{"t"};
  std::vector<int> out_channels, truth_cols;
  for (int c = 0; c < kChannels; ++c)
    if (layout.channels >> c & 1u) {
      names.push_back(channel_name(c));
      out_channels.push_back(c);
    }
  names.push_back("used");
  for (int c = 0; c < kChannels; ++c)
    if (layout.truth_col[c] >= 0) {
      names.push_back("true_" + channel_name(c));
      truth_cols.push_back(layout.truth_col[c]);
    }
  std::string buf;
  codec::csv_format_header(names, buf);

  const bool progress = isatty(STDERR_FILENO);
  std::vector<double> values(names.size());
  fusion::ArraySample s;
  fusion::FusedSample f;
  std::size_t k = 0, next_report = 100000;
  bool written = true;  // false from the first failed write on: out.error() says why
  auto emit = [&](const std::vector<double>& r) {
    const double t = layout.t_col >= 0 ? r[static_cast<std::size_t>(layout.t_col)] : static_cast<double>(k) / o.rate;
    layout.to_sample(r, static_cast<std::int64_t>(std::llround(t * 1e9)), s);
    pipeline.process(s, f);
    std::size_t j = 0;
    values[j++] = t;
    for (int c : out_channels) values[j++] = (f.valid >> c & 1u) ? f.channel(c) : fusion::kNaN;
    values[j++] = static_cast<double>(f.used);
    for (int col : truth_cols) values[j++] = r[static_cast<std::size_t>(col)];
    codec::csv_format_row(values, buf);
    if (buf.size() > (1u << 20)) {
      written = written && out.write(buf);
      buf.clear();
    }
    if (progress && ++k >= next_report) {
      std::fprintf(stderr, "\rimufuse fuse: %zu samples", k);
      next_report += 100000;
    } else if (!progress) {
      ++k;
    }
  };
  for (const auto& r : head) emit(r);
  head.clear();
  if (st == Status::Row) {
    while (written && (st = next_row(row)) == Status::Row) emit(row);
    // The output is not committed: it goes, and nothing is left half-written.
    if (st == Status::Error) return fail(cmd, row_error, kExitData);
  }
  written = written && out.write(buf) && out.commit();
  if (progress && k >= 100000) std::fprintf(stderr, "\rimufuse fuse: %zu samples\n", k);
  if (!written) return fail(cmd, out.error(), kExitCantCreate);
  return kExitOk;
}

}  // namespace imufuse::tools
