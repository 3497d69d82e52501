// imufuse allan (SPEC §5): overlapping Allan deviation of recorded columns,
// the IEEE 952 noise terms per column, and optionally the plot, the white-
// region covariance R and a Kalibr imu.yaml.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <unordered_set>
#include <vector>

#include "adev_plot.hpp"
#include "atomic_output.hpp"
#include "cli_options.hpp"
#include "column_reader.hpp"
#include "commands.hpp"
#include "csv.hpp"
#include "imufuse/fusion/allan.hpp"
#include "kalibr_yaml.hpp"
#include "quote.hpp"
#include "time_column.hpp"

namespace imufuse::tools {
namespace {

namespace allan = fusion::allan;
using codec::escaped;
using codec::quote;
constexpr const char* kCmd = "allan";

struct Options {
  std::string input, output, plot, kalibr, covariance, columns, taus = "octave";
  double rate = 0;  // 0: not given
};

// A stage's outcome: keep going, or stop with this exit status (the message
// is already on stderr).
using Status = std::optional<int>;

struct Column {
  std::string name;
  std::vector<double> y;
  std::vector<allan::Point> adev;
  allan::NoiseFit fit;
};

struct Input {
  std::vector<Column> columns;
  std::size_t samples = 0;
  double fs = 1;
  std::string rate_source;
};

bool is_default_column(const std::string& name) {
  return name != "t" && name != "used" && name.rfind("true_", 0) != 0;
}

// SI unit of a SPEC §5 column and of its rate, from the name; empty when unknown.
std::pair<std::string, std::string> units_of(const std::string& name) {
  if (name.rfind("gyro", 0) == 0) return {"rad/s", "rad/s\u00b2"};
  if (name.rfind("accel", 0) == 0) return {"m/s\u00b2", "m/s\u00b3"};
  if (name.rfind("temp", 0) == 0) return {"\u00b0C", "\u00b0C/s"};
  return {};
}

std::string trimmed(std::string s) {
  const auto a = s.find_first_not_of(" \t");
  const auto b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

Status parse(int argc, char** argv, Options& o) {
  po::options_description desc("options");
  desc.add_options()
      ("input,i", po::value(&o.input)->required(), "recording: CSV with a header, or whitespace-separated columns")
      ("rate", po::value(&o.rate), "sample rate, Hz (default: from the t column, else 1)")
      ("columns", po::value(&o.columns), "columns to analyse, A,B,... (default: all but t, used, true_*)")
      ("taus", po::value(&o.taus), "tau grid: octave (default), decade or all")
      ("output,o", po::value(&o.output)->required(), "ADEV output, long CSV: column,tau_s,m,terms,adev")
      ("plot", po::value(&o.plot), "also plot to this .svg or .png")
      ("kalibr", po::value(&o.kalibr), "also write a Kalibr imu.yaml (needs gyro_x..z, accel_x..z)")
      ("covariance", po::value(&o.covariance), "also write the white-noise covariance R (units^2/Hz) as CSV");
  po::variables_map vm;
  const std::string synopsis =
      "imufuse allan -i FILE [--rate HZ] [--columns A,B] [--taus octave|decade|all] -o ADEV.csv\n"
      "       [--plot ADEV.svg|.png] [--kalibr IMU.yaml] [--covariance R.csv]\n\n"
      "Overlapping Allan deviation per column, and the noise terms read off it:\n"
      "N (white noise density, per sqrt(Hz), at tau = 1 s), B (bias instability,\n"
      "min sigma / 0.664) and K (rate random walk, per s per sqrt(Hz), at tau = 3 s).\n"
      "A row may have at most " + std::to_string(codec::kMaxColumns) + " columns (and " +
      std::to_string(codec::kMaxLineBytes) + " bytes); the outputs are written\n"
      "together when all are ready, or none of them is.";
  // An empty positional description makes Boost reject stray arguments
  // instead of dropping them silently.
  const po::positional_options_description none;
  if (auto st = parse_options(argc, argv, synopsis, desc, vm, &none)) return st;
  if (o.taus != "octave" && o.taus != "decade" && o.taus != "all")
    return fail(kCmd, "--taus must be octave, decade or all, not " + quote(o.taus), kExitUsage);
  if (vm.count("rate") && !(o.rate > 0 && std::isfinite(o.rate)))
    return fail(kCmd, "--rate must be a positive number of Hz", kExitUsage);
  if (!o.plot.empty() && !plot_format_for(o.plot))
    return fail(kCmd, "--plot " + o.plot + ": the file name must end in .svg or .png", kExitUsage);
  return std::nullopt;
}

// Which columns to load: the header is read once on its own, so a raw
// recording's 30-odd columns are not all held in memory to analyse three.
Status choose_columns(const Options& o, std::vector<std::string>& wanted, bool& need_t) {
  std::ifstream in(o.input);
  if (!in) return fail(kCmd, "cannot open " + o.input + ": " + std::strerror(errno), kExitNoInput);
  codec::NumericTable head;
  std::string err;
  if (!codec::load_numeric_header(in, o.input, head, &err)) return fail(kCmd, err, kExitData);
  if (!o.columns.empty()) {
    // Sets, not searches: linear however wide the file and the list.
    const std::unordered_set<std::string> names(head.names.begin(), head.names.end());
    std::unordered_set<std::string> chosen;
    std::stringstream list(o.columns);
    std::string item;
    while (std::getline(list, item, ',')) {
      item = trimmed(item);
      if (item.empty()) return fail(kCmd, "--columns: empty column name in " + quote(o.columns), kExitUsage);
      if (!names.count(item)) return fail(kCmd, codec::csv_missing_column(o.input, item, head.names), kExitUsage);
      // Twice is a slip (a,a for a,b): analysing one column twice hides it.
      if (!chosen.insert(item).second)
        return fail(kCmd, "--columns: column " + quote(item) + " is given twice", kExitUsage);
      wanted.push_back(item);
    }
  } else {
    for (const auto& n : head.names)
      if (!head.had_header || is_default_column(n)) wanted.push_back(n);
    if (wanted.empty()) return fail(kCmd, o.input + ": no data columns (only t, used, true_*)", kExitData);
  }
  const bool has_t = std::find(head.names.begin(), head.names.end(), "t") != head.names.end();
  need_t = head.had_header && has_t && o.rate == 0;
  return std::nullopt;
}

// Rate from the time stamps: their mean spacing, after checking they rise.
Status rate_from_t(const std::vector<double>& t, const std::string& path, double& fs) {
  if (t.size() < 2) return fail(kCmd, path + ": fewer than 2 samples to take the rate from t", kExitData);
  std::size_t gap_at = 0;
  double gap = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    // time_step_error decides and words it; the plain test spares a day's
    // 17 M samples a call each.
    if (!(i ? t[i] > t[i - 1] : !std::isnan(t[i])))
      if (const std::string why = time_step_error(i ? t[i - 1] : NAN, t[i]); !why.empty())
        return fail(kCmd, path + ": data row " + std::to_string(i + 1) + ": " + why, kExitData);
    if (i && t[i] - t[i - 1] > gap) gap = t[i] - t[i - 1], gap_at = i;
  }
  const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  fs = 1 / dt;
  if (gap > 1.5 * dt)
    std::fprintf(stderr,
                 "imufuse allan: warning: %s: gap of %.6g s in t at data row %zu (mean step %.6g s); "
                 "ADEV assumes evenly spaced samples\n",
                 path.c_str(), gap, gap_at + 1, dt);
  return std::nullopt;
}

Status load(const Options& o, Input& in) {
  std::vector<std::string> wanted;
  bool need_t = false;
  if (auto st = choose_columns(o, wanted, need_t)) return st;
  std::vector<std::string> load_names = wanted;
  if (need_t && std::find(wanted.begin(), wanted.end(), "t") == wanted.end()) load_names.push_back("t");
  // Mapped and parsed on every core, only these columns converted: a day at
  // 200 Hz is 2.8 GB (column_reader.hpp).
  codec::ColumnData table;
  std::string err;
  switch (codec::read_columns(o.input, load_names, table, &err)) {
    case codec::ReadStatus::Ok:
      break;
    case codec::ReadStatus::CannotOpen:
      return fail(kCmd, err, kExitNoInput);
    case codec::ReadStatus::BadData:
      return fail(kCmd, err, kExitData);
  }
  in.samples = table.rows;
  if (o.rate > 0) {
    in.fs = o.rate, in.rate_source = "--rate";
  } else if (need_t) {
    const auto it = std::find(load_names.begin(), load_names.end(), "t");
    if (auto st = rate_from_t(table.columns[it - load_names.begin()], o.input, in.fs)) return st;
    in.rate_source = "from t";
  } else {
    in.fs = 1, in.rate_source = "default, no --rate";
    std::fprintf(stderr, "imufuse allan: no --rate and no t column: taking 1 Hz\n");
  }
  for (std::size_t c = 0; c < wanted.size(); ++c) {
    if (const std::size_t r = table.first_empty[c]; r != codec::kNoRow)
      return fail(kCmd, o.input + ": column " + quote(wanted[c]) + " has an empty cell in data row " +
                            std::to_string(r + 1) + " (ADEV needs every sample)", kExitData);
    in.columns.push_back({wanted[c], std::move(table.columns[c]), {}, {}});
  }
  if (in.samples < 3)
    return fail(kCmd, o.input + ": " + std::to_string(in.samples) +
                          " samples; the shortest tau needs at least 3", kExitData);
  return std::nullopt;
}

allan::TauGrid grid_of(const std::string& taus) {
  if (taus == "decade") return allan::TauGrid::Decade;
  if (taus == "all") return allan::TauGrid::All;
  return allan::TauGrid::Octave;
}

// The columns are independent: one thread per core takes the next one.
void analyse(Input& in, const std::vector<std::size_t>& ms) {
  const bool long_input = in.samples * in.columns.size() >= 5'000'000;
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    try {
      // One work array per thread, as long as the record, for all its columns:
      // a fresh one per column adds half as much again in page faults.
      const std::size_t size = in.samples + 1;
      std::unique_ptr<double[]> scratch;
      for (std::size_t c; (c = next++) < in.columns.size();) {
        if (!scratch) scratch = std::make_unique_for_overwrite<double[]>(size);
        Column& col = in.columns[c];
        if (long_input)
          std::fprintf(stderr, "imufuse allan: %s (%zu/%zu)\n", escaped(col.name).c_str(), c + 1,
                       in.columns.size());
        col.adev = allan::overlapping_adev(col.y, in.fs, ms, {scratch.get(), size});
        col.fit = allan::fit_noise(col.adev);
      }
    } catch (...) {
      const std::lock_guard lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      next = in.columns.size();
    }
  };
  const std::size_t threads =
      std::min<std::size_t>(in.columns.size(), std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) {
    try {
      pool.emplace_back(work);
    } catch (const std::system_error&) {
      break;  // fewer threads do the same work
    }
  }
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

// R over the tau range where every column is white, so that all entries
// average the same points and the matrix stays positive semi-definite.
// Consumes the samples (nothing later needs them): each column's phase
// takes the place of its rate series.
Status white_covariance_matrix(Input& in, const std::vector<std::size_t>& ms,
                               std::vector<std::vector<double>>& r) {
  double lo = 0, hi = INFINITY;
  for (const Column& c : in.columns) {
    if (!c.fit.N_found)
      return fail(kCmd, "--covariance: column " + quote(c.name) + " has no white-noise (-1/2) region", kExitData);
    lo = std::max(lo, c.fit.N_tau_min), hi = std::min(hi, c.fit.N_tau_max);
  }
  std::vector<std::size_t> white_ms;
  for (std::size_t m : ms)
    if (static_cast<double>(m) / in.fs >= lo * (1 - 1e-9) && static_cast<double>(m) / in.fs <= hi * (1 + 1e-9))
      white_ms.push_back(m);
  if (white_ms.empty()) {
    std::string ranges;
    for (const Column& c : in.columns) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s%s %.3g-%.3g s", ranges.empty() ? "" : ", ", escaped(c.name).c_str(),
                    c.fit.N_tau_min, c.fit.N_tau_max);
      ranges += buf;
    }
    return fail(kCmd, "--covariance: the columns' white-noise regions do not overlap (" + ranges + ")", kExitData);
  }
  const std::size_t k = in.columns.size();
  std::vector<allan::Phase> phases;
  for (Column& c : in.columns) {
    phases.push_back(allan::phase_of(c.y));
    std::vector<double>().swap(c.y);
  }
  r.assign(k, std::vector<double>(k, 0));
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = i; j < k; ++j) {
      const auto acov = allan::overlapping_acov(phases[i], phases[j], in.fs, white_ms);
      r[i][j] = r[j][i] = allan::white_covariance(acov, lo, hi);
    }
  return std::nullopt;
}

std::string format_adev_csv(const Input& in) {
  std::string out = "column,tau_s,m,terms,adev\n";
  for (const Column& c : in.columns)
    for (const auto& p : c.adev) {
      out += c.name + ",";
      const double row[] = {p.tau_s, static_cast<double>(p.m), static_cast<double>(p.terms), p.value};
      codec::csv_format_row(row, out);
    }
  return out;
}

std::string format_covariance_csv(const Input& in, const std::vector<std::vector<double>>& r) {
  std::vector<std::string> header = {"column"};
  for (const Column& c : in.columns) header.push_back(c.name);
  std::string out;
  codec::csv_format_header(header, out);
  for (std::size_t i = 0; i < r.size(); ++i) {
    out += in.columns[i].name + ",";
    codec::csv_format_row(r[i], out);
  }
  return out;
}

// Worst (largest) value over the three axes of `kind` ("gyro", "accel").
Status kalibr_terms(const Input& in, const std::string& kind, KalibrTerm& n, KalibrTerm& k) {
  for (const char* axis : {"_x", "_y", "_z"}) {
    const std::string name = kind + axis;
    const auto it = std::find_if(in.columns.begin(), in.columns.end(),
                                 [&](const Column& c) { return c.name == name; });
    if (it == in.columns.end())
      return fail(kCmd, "--kalibr needs the fused columns gyro_x..z and accel_x..z; '" + name +
                            "' is not among those analysed", kExitUsage);
    if (it->fit.N > n.value) n = {it->fit.N, !it->fit.N_found, name};
    if (it->fit.K > k.value) k = {it->fit.K, !it->fit.K_found, name};
  }
  return std::nullopt;
}

// The output files, opened (as temporaries) before the analysis so that an
// unwritable one is found at once, and committed together at the end.
struct Outputs {
  AtomicOutput adev, plot, kalibr, covariance;
};

Status open_outputs(const Options& o, Outputs& out) {
  const std::pair<const std::string*, AtomicOutput*> files[] = {
      {&o.output, &out.adev}, {&o.plot, &out.plot}, {&o.kalibr, &out.kalibr}, {&o.covariance, &out.covariance}};
  for (const auto& [path, file] : files)
    if (!path->empty() && !file->open(*path)) return fail(kCmd, file->error(), kExitCantCreate);
  return std::nullopt;
}

std::string g4(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

void print_table(const Options& o, const Input& in) {
  std::printf("%s: %zu samples at %.6g Hz (%s), %s taus\n", o.input.c_str(), in.samples, in.fs,
              in.rate_source.c_str(), o.taus.c_str());
  // Names as the file spells them, less any control bytes.
  std::vector<std::string> names;
  for (const Column& c : in.columns) names.push_back(escaped(c.name, std::string::npos));
  std::size_t w = 6;
  for (const auto& n : names) w = std::max(w, n.size());
  const int iw = static_cast<int>(w);
  std::printf("%-*s  %-13s %-19s %-11s %-11s %s\n", iw, "column", "N /sqrt(Hz)", "white fit tau (s)",
              "B", "at tau (s)", "K /s/sqrt(Hz)");
  for (std::size_t i = 0; i < in.columns.size(); ++i) {
    const auto& f = in.columns[i].fit;
    // A zero bound means fit_noise had no point resting on enough clusters.
    const bool fitted = f.N_found || f.N > 0;
    const std::string n = f.N_found ? g4(f.N) : fitted ? "< " + g4(f.N) : "-";
    const std::string span = f.N_found ? g4(f.N_tau_min) + " - " + g4(f.N_tau_max)
                             : fitted  ? "no -1/2 region"
                                       : "too few samples";
    const std::string k = f.K_found ? g4(f.K) : fitted ? "< " + g4(f.K) + " (no +1/2 region)" : "-";
    std::printf("%-*s  %-13s %-19s %-11s %-11s %s\n", iw, names[i].c_str(), n.c_str(), span.c_str(),
                fitted ? g4(f.B).c_str() : "-", fitted ? g4(f.tau_B).c_str() : "-", k.c_str());
  }
  std::printf("units: N in the column's unit per sqrt(Hz) (gyro: rad/s/sqrt(Hz), accel: m/s^2/sqrt(Hz)),\n"
              "       B in the column's unit, K in the column's unit per s per sqrt(Hz)\n"
              "       (gyro: rad/s^2/sqrt(Hz), accel: m/s^3/sqrt(Hz)); '<' marks an upper bound\n");
}

}  // namespace

int cmd_allan(int argc, char** argv) {
  Options o;
  if (auto st = parse(argc, argv, o)) return *st;
  Input in;
  if (auto st = load(o, in)) return *st;
  Outputs out;
  if (auto st = open_outputs(o, out)) return *st;
  const auto ms = allan::cluster_sizes(in.samples, grid_of(o.taus));
  // sum over m of (N - 2m + 1) ~ N^2/4 for the full grid.
  const double work = static_cast<double>(in.samples) * static_cast<double>(in.samples) / 4;
  if (o.taus == "all" && work * static_cast<double>(in.columns.size()) > 2e10)
    std::fprintf(stderr, "imufuse allan: warning: --taus all on %zu samples is ~%.1e terms per column; "
                 "this will take a long time (octave or decade are O(N log N))\n", in.samples, work);
  analyse(in, ms);

  // Everything that can fail on the data is settled before any file is written.
  std::vector<std::vector<double>> r;
  if (!o.covariance.empty())
    if (auto st = white_covariance_matrix(in, ms, r)) return *st;
  KalibrImu imu;
  if (!o.kalibr.empty()) {
    if (auto st = kalibr_terms(in, "gyro", imu.gyroscope_noise_density, imu.gyroscope_random_walk)) return *st;
    if (auto st = kalibr_terms(in, "accel", imu.accelerometer_noise_density, imu.accelerometer_random_walk))
      return *st;
    imu.update_rate = in.fs;
    imu.source = "imufuse allan on " + o.input + ": overlapping ADEV, worst of the x/y/z axes";
  }
  std::string plot;
  if (!o.plot.empty()) {
    std::vector<AdevCurve> curves;
    for (const Column& c : in.columns) {
      auto [unit, per_s] = units_of(c.name);
      curves.push_back({c.name, c.adev, c.fit, unit, per_s});
    }
    char sub[512];
    std::snprintf(sub, sizeof sub, "%s \u2014 %zu samples at %.6g Hz, %s \u03c4 grid", o.input.c_str(),
                  in.samples, in.fs, o.taus.c_str());
    std::string err;
    if (!render_adev_plot(*plot_format_for(o.plot), curves, sub, plot, &err))
      return fail(kCmd, o.plot + ": " + err, kExitData);
  }

  // All the files or none.
  bool ok = out.adev.write(format_adev_csv(in));
  if (ok && out.covariance.is_open()) ok = out.covariance.write(format_covariance_csv(in, r));
  if (ok && out.kalibr.is_open()) ok = out.kalibr.write(format_kalibr_yaml(imu));
  if (ok && out.plot.is_open()) ok = out.plot.write(plot);
  std::string err;
  if (!ok || !commit_all({&out.adev, &out.covariance, &out.kalibr, &out.plot}, &err)) {
    for (const AtomicOutput* f : {&out.adev, &out.covariance, &out.kalibr, &out.plot})
      if (err.empty()) err = f->error();
    return fail(kCmd, err, kExitCantCreate);
  }
  print_table(o, in);
  return kExitOk;
}

}  // namespace imufuse::tools
