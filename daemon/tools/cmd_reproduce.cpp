// imufuse reproduce: the paper's Tables 2-5 and the oscillating test, rerun on
// the simulator and printed beside the paper's numbers.
#include <cstdio>
#include <sstream>

#include "cli_options.hpp"
#include "commands.hpp"
#include "paper_experiments.hpp"
#include "quote.hpp"

namespace imufuse::tools {
namespace {

constexpr const char* kSynopsis =
    "imufuse reproduce [--quick] [--seed N] [--only static,rate,oscillate]\n"
    "         [--static-seconds S] [--rate-seconds S] [--square]\n\n"
    "Runs the paper's static (Table 2), constant-rate (Tables 3-5) and oscillating\n"
    "experiments on the simulated array with the paper's Table 1 noise at 200 Hz and\n"
    "prints each figure as `simulated (paper)`. The simulator has white noise only; the\n"
    "paper's rig also had turntable vibration, so its fused dynamic sigmas are larger.";

void print_static(const StaticResult& r) {
  std::printf("\nTable 2. Noise densities of the static test: simulated (paper)\n");
  std::printf("  %-7s %-18s %-18s %-18s %-18s\n", "sensor", "Gx deg/sqrt(s)", "Gy deg/sqrt(s)", "Gz deg/sqrt(s)",
              "Az m/s^2/sqrt(s)");
  for (int row = 0; row < 5; ++row) {
    std::printf("  %-7s", row < 4 ? std::to_string(row + 1).c_str() : "KF");
    for (int col = 0; col < 4; ++col) {
      char cell[32];
      std::snprintf(cell, sizeof cell, "%.4f (%.4f)", r.density[row][col], paper::kTable2[row][col]);
      std::printf(" %-18s", cell);
    }
    std::printf("\n");
  }
  std::printf("  %-7s", "bound");
  for (int col = 0; col < 4; ++col) std::printf(" %-18.4f", r.bound[col]);
  std::printf("\n  KF / bound:");
  for (int col = 0; col < 4; ++col) std::printf(" %.3f", r.density[4][col] / r.bound[col]);
  std::printf("   (bound = (sum 1/N_i^2)^-1/2 of the simulated sensors)\n");
}

void print_table3(const std::vector<RateResult>& results) {
  std::printf("\nTable 3. Standard deviation of the z gyros, deg/s: simulated (paper)\n");
  std::printf("  %-10s %-17s %-17s %-17s %-17s %-17s\n", "rate deg/s", "Gz1", "Gz2", "Gz3", "Gz4", "sigma_m");
  for (int p = 5; p >= 0; --p) {  // the paper lists 12 .. 150
    const double rate = paper::kTable3Rates[5 - p];
    for (const auto& r : results) {
      if (r.rate_dps != rate) continue;
      std::printf("  %-10.0f", rate);
      for (int i = 0; i < 5; ++i) {
        char cell[32];
        std::snprintf(cell, sizeof cell, "%.4f (%.4f)", i < 4 ? r.sigma_sensor[i] : r.sigma_m,
                      paper::kTable3[5 - p][i]);
        std::printf(" %-17s", cell);
      }
      std::printf("\n");
    }
  }
}

void print_rate_table(const RateResult& r, const std::vector<paper::Row>& paper_rows, const char* worst) {
  std::printf("  %-6s %-18s %-17s %-17s %s/sigma_KF\n", "BW Hz", "Q deg^2/s^3", "sigma_KF deg/s", "sigma_m/sigma_KF",
              worst);
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    const RateRow& x = r.rows[k];
    const paper::Row* p = k < paper_rows.size() ? &paper_rows[k] : nullptr;
    char q[32], s[32], m[32], w[32];
    std::snprintf(q, sizeof q, "%.4f (%.4f)", x.q_deg2, p ? p->q : 0);
    std::snprintf(s, sizeof s, "%.4f (%.4f)", x.sigma_kf, p ? p->sigma_kf : 0);
    std::snprintf(m, sizeof m, "%.2f (%.2f)", x.sigma_m_ratio, p ? p->sigma_m_ratio : 0);
    if (p && p->worst_ratio > 0)
      std::snprintf(w, sizeof w, "%.2f (%.2f)", x.worst_ratio, p->worst_ratio);
    else
      std::snprintf(w, sizeof w, "%.2f (-)", x.worst_ratio);
    std::printf("  %-6.0f %-18s %-17s %-17s %s\n", x.bandwidth_hz, q, s, m, w);
  }
}

void print_oscillate(const OscillateResult& r, bool square) {
  std::printf("\nOscillating test (%s, 45 deg/s, period 4 s, 120 s): simulated (paper)\n", square ? "square" : "sine");
  std::printf("  peak of any single sensor   %6.2f deg/s (%.2f)\n", r.sensor_peak_dps, paper::kOscSensorPeak);
  std::printf("  peak of KF, BW = 1 Hz       %6.2f deg/s (%.2f)\n", r.kf_peak_dps[0], paper::kOscKf1Hz);
  std::printf("  peak of KF, BW = 2 Hz       %6.2f deg/s (%.2f)\n", r.kf_peak_dps[1], paper::kOscKf2Hz);
  std::printf("  noise (vs the truth through the same filter): KF 1 Hz %.4f, KF 2 Hz %.4f,"
              " averaging %.4f deg/s\n", r.kf_noise[0], r.kf_noise[1], r.average_rms_error);
  std::printf("  rms error vs the truth itself:                 KF 1 Hz %.4f, KF 2 Hz %.4f deg/s\n",
              r.kf_rms_error[0], r.kf_rms_error[1]);
  std::printf("  (the paper shows the KF less noisy than averaging in its Fig. 12, with no number; a\n"
              "   random-walk filter lags a 0.25 Hz signal, which the second line shows and its\n"
              "   Fig. 11 shows as the lower peak at 1 Hz)\n");
}

}  // namespace

int cmd_reproduce(int argc, char** argv) {
  const char* cmd = "reproduce";
  ExperimentSettings s;
  std::string only = "static,rate,oscillate";
  po::options_description desc("options");
  desc.add_options()
      ("quick", "shorter runs (static 10 min, each rate 2 min): about 5x faster, noisier")
      ("seed", po::value(&s.seed)->default_value(1), "simulator seed")
      ("only", po::value(&only), "comma-separated subset of: static, rate, oscillate")
      ("static-seconds", po::value(&s.static_seconds), "length of the static run (default 7200, the paper's)")
      ("rate-seconds", po::value(&s.rate_seconds), "length of each constant-rate run (default 600)")
      ("square", "square-wave oscillation instead of a sine");
  po::variables_map vm;
  if (auto status = parse_options(argc, argv, kSynopsis, desc, vm)) return *status;
  if (vm.count("quick")) {
    if (!vm.count("static-seconds")) s.static_seconds = 600;
    if (!vm.count("rate-seconds")) s.rate_seconds = 120;
  }
  s.oscillate_square = vm.count("square") > 0;
  if (!(s.static_seconds >= 60) || !(s.rate_seconds >= 10))
    return fail(cmd, "--static-seconds must be >= 60 and --rate-seconds >= 10", kExitUsage);
  bool want_static = false, want_rate = false, want_osc = false;
  std::stringstream list(only);
  for (std::string item; std::getline(list, item, ',');) {
    if (item == "static") want_static = true;
    else if (item == "rate") want_rate = true;
    else if (item == "oscillate") want_osc = true;
    else return fail(cmd, "--only: " + codec::quote(item) + " is not static, rate or oscillate", kExitUsage);
  }

  std::printf("imufuse reproduce: the paper's experiments on the simulated array\n");
  std::printf("(4 sensors, Table 1 noise, 200 Hz, +-2000 deg/s and +-4 g, seed %llu)\n",
              static_cast<unsigned long long>(s.seed));
  std::fflush(stdout);
  if (want_static) {
    std::fprintf(stderr, "imufuse reproduce: static test, %.0f s simulated...\n", s.static_seconds);
    print_static(run_static(s));
    std::fflush(stdout);
  }
  if (want_rate) {
    std::vector<RateResult> results;
    const std::vector<double> bw150 = {5, 10, 15, 20, 25, 30, 35, 40, 50, 60};
    const std::vector<double> bw = {5, 10, 15, 20};
    for (double rate : {150.0, 90.0, 60.0, 42.0, 24.0, 12.0}) {
      std::fprintf(stderr, "imufuse reproduce: constant rate %.0f deg/s, %.0f s simulated...\n", rate, s.rate_seconds);
      results.push_back(run_constant_rate(s, rate, rate == 150 ? bw150 : bw));
    }
    print_table3(results);
    std::printf("\nTable 4. Constant rate 150 deg/s: simulated (paper)\n");
    print_rate_table(results[0], paper::kTable4, "sigma_gz1");
    std::printf("  averaging: sigma %.4f deg/s (%.4f)\n", results[0].sigma_average, paper::kAverage150);
    std::printf("\nTable 5. Constant rates 90, 60, 42, 24, 12 deg/s: simulated (paper)\n");
    for (int k = 0; k < 5; ++k) {
      std::printf(" omega = %.0f deg/s\n", paper::kTable5Rates[k]);
      print_rate_table(results[static_cast<std::size_t>(k) + 1], paper::kTable5[k], "sigma_gz1");
    }
    std::printf("  (the paper's 90 deg/s table divides by its noisiest sensor there, Gz4)\n");
    std::fflush(stdout);
  }
  if (want_osc) {
    std::fprintf(stderr, "imufuse reproduce: oscillating test...\n");
    print_oscillate(run_oscillate(s), s.oscillate_square);
  }
  std::printf("\nThe simulator has white sensor noise only, from Table 1. The paper's rig also\n"
              "shook (turntable vibration), which is common to all sensors and which no fusion\n"
              "removes: its fused and filtered sigmas (Tables 4 and 5) are larger than ours, and\n"
              "its raw Table 3 sigmas grow with the rate, while ours do not (ours are larger at\n"
              "12 and 24 deg/s, where the paper's sensors were quieter than its Table 1).\n");
  return kExitOk;
}

}  // namespace imufuse::tools
