// Allan deviation, covariance and noise fits (SPEC §2) against the
// definition, against Stable32 and the published NIST SP 1065 test sets, and
// on synthetic noise with known parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "imufuse/fusion/allan.hpp"

using namespace imufuse::fusion::allan;

namespace {

// The definition as printed, cluster averages of the rate, O(N m), in long
// double: sigma^2 = sum_k (ybar_{k+m} - ybar_k)^2 / (2 (N - 2m + 1)).
double direct_adev(const std::vector<double>& y, std::size_t m) {
  const std::size_t n = y.size();
  const std::size_t terms = n - 2 * m + 1;
  long double sum = 0;
  for (std::size_t k = 0; k < terms; ++k) {
    long double a = 0, b = 0;
    for (std::size_t j = 0; j < m; ++j) {
      a += y[k + j];
      b += y[k + m + j];
    }
    const long double d = (b - a) / static_cast<long double>(m);
    sum += d * d;
  }
  return static_cast<double>(std::sqrt(sum / (2.0L * static_cast<long double>(terms))));
}

double direct_acov(const std::vector<double>& yi, const std::vector<double>& yj, std::size_t m) {
  const std::size_t terms = yi.size() - 2 * m + 1;
  long double sum = 0;
  for (std::size_t k = 0; k < terms; ++k) {
    long double ai = 0, bi = 0, aj = 0, bj = 0;
    for (std::size_t j = 0; j < m; ++j) {
      ai += yi[k + j], bi += yi[k + m + j];
      aj += yj[k + j], bj += yj[k + m + j];
    }
    sum += (bi - ai) * (bj - aj) / (static_cast<long double>(m) * m);
  }
  return static_cast<double>(sum / (2.0L * static_cast<long double>(terms)));
}

std::vector<double> white(std::size_t n, double sd, std::uint64_t seed, double mean = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sd);
  std::vector<double> y(n);
  for (auto& v : y) v = mean + g(rng);
  return y;
}

std::vector<double> read_column(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

struct Stable32Row {
  std::size_t af, terms;
  double tau, sigma;
};

// A Stable32 "run" listing: "AF Tau # Alpha MinSigma Sigma MaxSigma", '#' comments.
std::vector<Stable32Row> read_stable32(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::vector<Stable32Row> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#')
      continue;
    std::istringstream s(line);
    Stable32Row r{};
    int alpha;
    double lo, hi;
    s >> r.af >> r.tau >> r.terms >> alpha >> lo >> r.sigma >> hi;
    EXPECT_FALSE(s.fail()) << path << ": " << line;
    rows.push_back(r);
  }
  return rows;
}

// Half a unit in the last of `digits` significant digits of `printed`: the
// most a correctly rounded listing can be off by.
double half_ulp(double printed, int digits) {
  const double e = std::floor(std::log10(std::abs(printed)));
  return 0.5 * std::pow(10.0, e - (digits - 1)) * (1 + 1e-9);
}

void expect_matches_stable32(const std::vector<double>& y, double fs, const std::string& file,
                             double scale = 1) {
  const auto rows = read_stable32(std::string(IMUFUSE_TEST_DATA) + "/allan/stable32/" + file);
  ASSERT_FALSE(rows.empty());
  std::vector<std::size_t> ms;
  for (const auto& r : rows) ms.push_back(r.af);
  const auto pts = overlapping_adev(y, fs, ms);
  ASSERT_EQ(pts.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    SCOPED_TRACE(file + " AF " + std::to_string(rows[i].af));
    EXPECT_EQ(pts[i].m, rows[i].af);
    EXPECT_EQ(pts[i].terms, rows[i].terms);
    EXPECT_NEAR(pts[i].tau_s, rows[i].tau, half_ulp(rows[i].tau, 5));
    // Stable32 prints 5 significant digits; we must agree to its rounding.
    EXPECT_NEAR(pts[i].value * scale, rows[i].sigma, half_ulp(rows[i].sigma, 5));
  }
}

// The NIST SP 1065 (W.J. Riley, "Handbook of Frequency Stability Analysis",
// 2008) §12.4 1000-point test set: n_0 = 1234567890,
// n_{i+1} = 16807 n_i mod 2147483647, frequency y_i = n_i / 2147483647.
std::vector<double> nbs14_1000() {
  std::vector<double> y;
  std::uint64_t n = 1234567890;
  for (int i = 0; i < 1000; ++i) {
    y.push_back(static_cast<double>(n) / 2147483647.0);
    n = (16807 * n) % 2147483647;
  }
  return y;
}

}  // namespace

// ---- cluster sizes -----------------------------------------------------------

TEST(AllanClusterSizes, TooFewSamplesGiveNone) {
  for (std::size_t n : {0, 1, 2}) {
    EXPECT_TRUE(cluster_sizes(n, TauGrid::Octave).empty()) << n;
    EXPECT_TRUE(cluster_sizes(n, TauGrid::Decade).empty()) << n;
    EXPECT_TRUE(cluster_sizes(n, TauGrid::All).empty()) << n;
  }
  EXPECT_EQ(cluster_sizes(3, TauGrid::All), std::vector<std::size_t>{1});
  EXPECT_EQ(cluster_sizes(4, TauGrid::Octave), std::vector<std::size_t>{1});
}

TEST(AllanClusterSizes, StopAtHalfOfNMinusOne) {
  // floor((n-1)/2): 5 -> 2, 6 -> 2, 7 -> 3; the last m leaves N - 2m + 1 >= 2 terms.
  EXPECT_EQ(cluster_sizes(5, TauGrid::All), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(cluster_sizes(6, TauGrid::All), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(cluster_sizes(7, TauGrid::All), (std::vector<std::size_t>{1, 2, 3}));
  EXPECT_EQ(cluster_sizes(9, TauGrid::Octave), (std::vector<std::size_t>{1, 2, 4}));
  EXPECT_EQ(cluster_sizes(8, TauGrid::Octave), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(cluster_sizes(2001, TauGrid::Decade),
            (std::vector<std::size_t>{1, 2, 4, 10, 20, 40, 100, 200, 400, 1000}));
  EXPECT_EQ(cluster_sizes(2000, TauGrid::Decade).back(), 400u);
  const auto all = cluster_sizes(1001, TauGrid::All);
  ASSERT_EQ(all.size(), 500u);
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i], i + 1);
}

// Stable32's and allantools' decade grid is 1, 2, 4 x 10^k (SPEC §5).
TEST(AllanClusterSizes, DecadeGridIsOneTwoFourTimesPowersOfTen) {
  EXPECT_EQ(cluster_sizes(17'280'000, TauGrid::Decade),
            (std::vector<std::size_t>{1, 2, 4, 10, 20, 40, 100, 200, 400, 1'000, 2'000, 4'000, 10'000, 20'000,
                                      40'000, 100'000, 200'000, 400'000, 1'000'000, 2'000'000, 4'000'000}));
  EXPECT_EQ(cluster_sizes(9, TauGrid::Decade), (std::vector<std::size_t>{1, 2, 4}));
  EXPECT_EQ(cluster_sizes(8, TauGrid::Decade), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(cluster_sizes(81, TauGrid::Decade), (std::vector<std::size_t>{1, 2, 4, 10, 20, 40}));
}

TEST(AllanClusterSizes, OctaveGridForADay) {
  const auto ms = cluster_sizes(17'280'000, TauGrid::Octave);
  ASSERT_EQ(ms.size(), 24u);  // 2^23 = 8388608 <= 8639999 < 2^24
  EXPECT_EQ(ms.front(), 1u);
  EXPECT_EQ(ms.back(), std::size_t{1} << 23);
}

TEST(AllanAdev, SkipsClusterSizesWithoutTerms) {
  const auto y = white(10, 1, 1);
  const std::vector<std::size_t> ms = {0, 1, 5, 6, 100};
  const auto pts = overlapping_adev(y, 1, ms);
  ASSERT_EQ(pts.size(), 2u);  // m = 5 still has N - 2m + 1 = 1 term
  EXPECT_EQ(pts[0].m, 1u);
  EXPECT_EQ(pts[1].m, 5u);
  EXPECT_EQ(pts[1].terms, 1u);
  EXPECT_TRUE(overlapping_adev(std::vector<double>{}, 1, ms).empty());
}

// ---- against the definition ------------------------------------------------

TEST(AllanAdev, MatchesTheDefinitionForManyClusterSizes) {
  const auto y = white(3000, 0.7, 42, 0.25);
  std::vector<std::size_t> ms;
  for (std::size_t m = 1; m <= 40; ++m) ms.push_back(m);
  for (std::size_t m : {64, 101, 256, 500, 777, 1000, 1234, 1499}) ms.push_back(m);
  const double fs = 50;
  const auto pts = overlapping_adev(y, fs, ms);
  ASSERT_EQ(pts.size(), ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const double ref = direct_adev(y, ms[i]);
    EXPECT_EQ(pts[i].m, ms[i]);
    EXPECT_EQ(pts[i].terms, y.size() - 2 * ms[i] + 1);
    EXPECT_DOUBLE_EQ(pts[i].tau_s, static_cast<double>(ms[i]) / fs);
    EXPECT_NEAR(pts[i].value, ref, 1e-12 * ref) << "m = " << ms[i];
  }
}

namespace {

// The definition through prefix sums in long double, O(N) per m, for records
// too long for direct_adev: sigma^2 = sum_k (A(k+m) - A(k))^2 / (2 m^2 terms),
// A(k) the sum of m centred samples from k.
double prefix_adev(const std::vector<double>& y, std::size_t m) {
  const std::size_t n = y.size(), terms = n - 2 * m + 1;
  long double mean = 0;
  for (double v : y) mean += v;
  mean /= static_cast<long double>(n);
  std::vector<long double> p(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) p[i + 1] = p[i] + (y[i] - mean);
  long double sum = 0;
  for (std::size_t k = 0; k < terms; ++k) {
    const long double d = (p[k + 2 * m] - p[k + m]) - (p[k + m] - p[k]);
    sum += d * d;
  }
  const long double md = static_cast<long double>(m);
  return static_cast<double>(std::sqrt(sum / (2.0L * md * md * static_cast<long double>(terms))));
}

}  // namespace

// The octave grid takes its own path (cluster sums, in two stages split at
// m = 8192, the second in groups of 8 residues): every length around those
// boundaries, against the definition.
TEST(AllanAdev, OctaveGridMatchesTheDefinitionAroundItsStageBoundaries) {
  for (std::size_t n : {3, 4, 5, 8, 9, 17, 100, 4097, 8193, 16383, 16384, 16385, 16391, 16392, 16400, 24577,
                        32768, 40000, 65543, 100003}) {
    const auto y = white(n, 0.3, n, 2.5);
    const auto ms = cluster_sizes(n, TauGrid::Octave);
    const auto pts = overlapping_adev(y, 100, ms);
    ASSERT_EQ(pts.size(), ms.size()) << n;
    for (std::size_t i = 0; i < ms.size(); ++i) {
      const double ref = ms[i] <= 8 ? direct_adev(y, ms[i]) : prefix_adev(y, ms[i]);
      EXPECT_EQ(pts[i].m, ms[i]);
      EXPECT_EQ(pts[i].terms, n - 2 * ms[i] + 1);
      EXPECT_NEAR(pts[i].value, ref, 1e-12 * ref) << "n = " << n << ", m = " << ms[i];
    }
  }
}

// Powers of two alone (any of them, in any order) take the octave path; one
// other m sends them all through the phase. The two agree, and a caller's
// work array gives what a fresh one gives.
TEST(AllanAdev, OctaveAndPhasePathsAgree) {
  const auto y = white(50'000, 1e-3, 11, 0.02);
  const std::vector<std::size_t> pow2 = {4096, 1, 16384, 2, 8};
  std::vector<std::size_t> mixed = pow2;
  mixed.push_back(3);
  const auto a = overlapping_adev(y, 200, pow2), b = overlapping_adev(y, 200, mixed);
  ASSERT_EQ(a.size(), pow2.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].m, pow2[i]);
    EXPECT_EQ(b[i].m, pow2[i]);
    EXPECT_NEAR(a[i].value, b[i].value, 1e-13 * b[i].value) << pow2[i];
  }
  std::vector<double> work(y.size() + 1, 123.0);
  const auto c = overlapping_adev(y, 200, pow2, work), d = overlapping_adev(y, 200, mixed, work);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(c[i].value, a[i].value);
  for (std::size_t i = 0; i < b.size(); ++i) EXPECT_EQ(d[i].value, b[i].value);
  // Too small a work array is not used.
  std::vector<double> small(10);
  EXPECT_EQ(overlapping_adev(y, 200, pow2, small)[0].value, a[0].value);
}

TEST(AllanAdev, LargeMeanLosesNoPrecision) {
  // Noise of 1e-3 on a mean of 1e7 (like the OCXO file in Hz): a naive
  // double cumulative sum reaches 1e10 after 1000 samples and keeps ~6 of
  // the noise's digits; the result must still match the definition.
  const auto y = white(4000, 1e-3, 7, 1e7);
  std::vector<double> centred(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) centred[i] = y[i] - 1e7;  // exact (Sterbenz)
  const std::vector<std::size_t> ms = {1, 2, 3, 7, 16, 100, 512, 1999};
  const auto pts = overlapping_adev(y, 1, ms);
  ASSERT_EQ(pts.size(), ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const double ref = direct_adev(centred, ms[i]);
    EXPECT_NEAR(pts[i].value, ref, 1e-11 * ref) << "m = " << ms[i];
  }
}

TEST(AllanAcov, MatchesTheDefinitionAndReducesToAvar) {
  auto a = white(2500, 1.0, 3);
  const auto b0 = white(2500, 0.5, 4);
  std::vector<double> b(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) b[i] = 0.3 * a[i] + b0[i] + 5.0;
  const std::vector<std::size_t> ms = {1, 2, 5, 13, 100, 600, 1249};
  const auto cov = overlapping_acov(a, b, 10, ms);
  const auto self = overlapping_acov(a, a, 10, ms);
  const auto dev = overlapping_adev(a, 10, ms);
  ASSERT_EQ(cov.size(), ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const double ref = direct_acov(a, b, ms[i]);
    // Cross terms can cancel, so compare against the scale of the variances.
    const double scale = direct_adev(a, ms[i]) * direct_adev(b, ms[i]);
    EXPECT_NEAR(cov[i].value, ref, 1e-12 * scale) << "m = " << ms[i];
    EXPECT_NEAR(self[i].value, dev[i].value * dev[i].value, 1e-12 * self[i].value);
    EXPECT_EQ(cov[i].terms, dev[i].terms);
  }
  EXPECT_TRUE(overlapping_acov(a, std::vector<double>(10), 1, ms).empty());
  // The prepared-phase form is the same computation.
  const Phase pa = phase_of(a), pb = phase_of(b);
  EXPECT_EQ(pa.samples(), a.size());
  const auto again = overlapping_acov(pa, pb, 10, ms);
  ASSERT_EQ(again.size(), cov.size());
  for (std::size_t i = 0; i < cov.size(); ++i) EXPECT_EQ(again[i].value, cov[i].value);
  EXPECT_TRUE(overlapping_acov(pa, phase_of(std::vector<double>(10)), 1, ms).empty());
}

// ---- against Stable32 (tests/data/allan/README.md) ---------------------------

TEST(AllanStable32, PinkNoiseOctave) {
  const auto y = read_column(std::string(IMUFUSE_TEST_DATA) + "/allan/pink_frequency.txt");
  ASSERT_EQ(y.size(), 10000u);
  expect_matches_stable32(y, 1.0, "pink_oadev_octave_tau0_1s.txt");
}

TEST(AllanStable32, PinkNoiseAllTauAt42s) {
  const auto y = read_column(std::string(IMUFUSE_TEST_DATA) + "/allan/pink_frequency.txt");
  expect_matches_stable32(y, 1.0 / 42.0, "pink_oadev_all_tau0_42s.txt");
}

TEST(AllanStable32, OcxoInHzWithLargeMean) {
  // Raw readings near 1e7 Hz; fractional frequency is (f - f0)/f0, and the
  // offset drops out of the ADEV, so ADEV(f)/1e7 must match.
  const auto f = read_column(std::string(IMUFUSE_TEST_DATA) + "/allan/ocxo_frequency_hz.txt");
  ASSERT_EQ(f.size(), 19982u);
  expect_matches_stable32(f, 1.0, "ocxo_oadev_all_tau0_1s.txt", 1e-7);
}

TEST(AllanStable32, Nbs14ThousandPoint) {
  const auto y = nbs14_1000();
  expect_matches_stable32(y, 1.0, "nbs14_1000pt_PHASE.DAT_oadev_all.txt");
}

// ---- against the published NIST SP 1065 tables -------------------------------

TEST(AllanNist, Nbs14ThousandPointPublishedTable) {
  // NIST SP 1065 §12.4, Table 31 ("Overlapping Allan Dev", 7 significant
  // digits); the same figures are in W.J. Riley, "The Calculation of Time
  // Domain Frequency Stability" (wriley.com/paper1ht.htm), Table III.
  const auto y = nbs14_1000();
  // The recurrence's first values as printed there, 0.52621 for n_1 etc.
  EXPECT_NEAR(y[1] * 2147483647.0, 395529916.0, 0.5);
  EXPECT_NEAR(y[2] * 2147483647.0, 1209410747.0, 0.5);
  EXPECT_NEAR(y[3] * 2147483647.0, 633705974.0, 0.5);
  const std::vector<std::size_t> ms = {1, 10, 100};
  const double published[] = {2.922319e-01, 9.159953e-02, 3.241343e-02};
  const auto pts = overlapping_adev(y, 1, ms);
  ASSERT_EQ(pts.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(pts[i].value, published[i], half_ulp(published[i], 7));
  EXPECT_EQ(pts[1].terms, 981u);
  EXPECT_EQ(pts[2].terms, 801u);
}

TEST(AllanNist, NbsMonograph140NinePointFrequencySet) {
  // NIST SP 1065 §12.1 (from NBS Monograph 140, Annex 8.E) and Riley's
  // "The Calculation of Time Domain Frequency Stability", Table II: the
  // frequency data 892 809 823 798 671 644 883 903 677 (10 phase points)
  // have Allan deviation 91.22945 at tau = 1 and overlapping ADEV 85.95287
  // at tau = 2.
  const std::vector<double> y = {892, 809, 823, 798, 671, 644, 883, 903, 677};
  const std::vector<std::size_t> ms = {1, 2};
  const auto pts = overlapping_adev(y, 1, ms);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_NEAR(pts[0].value, 91.22945, half_ulp(91.22945, 7));
  EXPECT_NEAR(pts[1].value, 85.95287, half_ulp(85.95287, 7));
  EXPECT_EQ(pts[0].terms, 8u);
  EXPECT_EQ(pts[1].terms, 6u);
}

// ---- noise fits --------------------------------------------------------------

namespace {
constexpr double kFs = 100;       // Hz
constexpr double kN = 1e-3;       // units/sqrt(Hz)
constexpr std::size_t kSamples = 1'000'000;

// First-order low-pass at `bw` Hz, time constant 1 / (2 pi bw): the shape the
// steady-state filter gives fused data.
std::vector<double> low_pass(std::vector<double> y, double bw) {
  const double a = std::exp(-2 * M_PI * bw / kFs);
  double s = 0;
  for (auto& v : y) v = s = a * s + (1 - a) * v;
  return y;
}

NoiseFit fit_of(const std::vector<double>& y, double fs = kFs) {
  const auto ms = cluster_sizes(y.size(), TauGrid::Octave);
  return fit_noise(overlapping_adev(y, fs, ms));
}
}  // namespace

TEST(AllanFit, WhiteNoiseRecoversNAndFindsNoK) {
  // Per-sample sigma of white noise with density N at fs is N sqrt(fs).
  for (std::uint64_t seed : {11, 12, 13}) {
    const auto y = white(kSamples, kN * std::sqrt(kFs), seed, 0.02);
    const NoiseFit f = fit_of(y);
    ASSERT_TRUE(f.N_found);
    EXPECT_NEAR(f.N, kN, 0.02 * kN) << seed;
    EXPECT_LE(f.N_tau_min, 0.02);
    EXPECT_GE(f.N_tau_max, 100.0);
    EXPECT_FALSE(f.K_found) << seed;
    // Without a +1/2 region K is only a bound, and a true K of zero obeys it.
    EXPECT_GT(f.K, 0);
    // The curve keeps falling, so the floor is at the longest usable tau.
    EXPECT_GE(f.tau_B, 300.0);
    EXPECT_NEAR(f.B * 0.664, kN / std::sqrt(f.tau_B), 0.3 * kN / std::sqrt(f.tau_B));
  }
}

TEST(AllanFit, ScalesWithTheSampleRate) {
  const auto y = white(200'000, kN * std::sqrt(400.0), 5);
  const NoiseFit f = fit_of(y, 400);
  ASSERT_TRUE(f.N_found);
  EXPECT_NEAR(f.N, kN, 0.03 * kN);
}

TEST(AllanFit, AgreesAcrossTauGrids) {
  const auto y = white(20'000, kN * std::sqrt(kFs), 17);
  for (TauGrid grid : {TauGrid::Octave, TauGrid::Decade, TauGrid::All}) {
    const auto ms = cluster_sizes(y.size(), grid);
    const NoiseFit f = fit_noise(overlapping_adev(y, kFs, ms));
    ASSERT_TRUE(f.N_found) << static_cast<int>(grid);
    EXPECT_NEAR(f.N, kN, 0.03 * kN) << static_cast<int>(grid);
    EXPECT_FALSE(f.K_found) << static_cast<int>(grid);
  }
}

TEST(AllanFit, FilteredWhiteNoiseIgnoresTheSuppressedShortTaus) {
  // A first-order low-pass (time constant 0.08 s) suppresses sigma below a
  // few time constants, where the slope passes through -1/2 on the way up.
  const auto y = low_pass(white(4 * kSamples, kN * std::sqrt(kFs), 21), 2.0);
  const NoiseFit f = fit_of(y);
  ASSERT_TRUE(f.N_found);
  // sigma*sqrt(tau) creeps up to N like 1 - 0.8 Tc/tau, and only the taus
  // past the knee count, so the scatter is wider than on raw white noise
  // (within 3 % over 40 seeds).
  EXPECT_NEAR(f.N, kN, 0.04 * kN);
  EXPECT_GE(f.N_tau_min, 0.5);  // well past the knee
  EXPECT_FALSE(f.K_found);
  // B is searched from the white region on, not in the suppressed part.
  EXPECT_GE(f.tau_B, f.N_tau_min);
}

TEST(AllanFit, SlowFilterWithoutWhiteRegionIsNotARandomWalk) {
  // Time constant 40 s in a 10^4 s record: below it the curve rises like a
  // random walk, then falls, and never settles on -1/2 within the usable
  // taus (up to 16 time constants). No K in 30 seeds; a record that ends
  // within ~4 time constants cannot be told from a random walk.
  const auto y = low_pass(white(kSamples, kN * std::sqrt(kFs), 71), 0.004);
  const NoiseFit f = fit_of(y);
  EXPECT_FALSE(f.N_found);
  EXPECT_FALSE(f.K_found);
  EXPECT_GT(f.N, 0);  // a bound, below the true N: the curve is suppressed
  EXPECT_LT(f.N, kN);
}

TEST(AllanFit, RandomWalkAddedIsFoundAsK) {
  // Bias random walk with K: per-step increment K sqrt(Ts). Crossover of the
  // two lines at tau_c = sqrt(3) N / K.
  const double K = 1e-4;
  auto y = white(kSamples, kN * std::sqrt(kFs), 31);
  std::mt19937_64 rng(32);
  std::normal_distribution<double> g(0, K / std::sqrt(kFs));
  double b = 0;
  for (auto& v : y) v += (b += g(rng));
  const NoiseFit f = fit_of(y);
  ASSERT_TRUE(f.N_found);
  EXPECT_NEAR(f.N, kN, 0.03 * kN);
  ASSERT_TRUE(f.K_found);
  EXPECT_NEAR(f.K, K, 0.3 * K);
  // The floor sits near the crossover, where sigma^2 = 2 N^2 / tau_c.
  const double tau_c = std::sqrt(3.0) * kN / K;
  EXPECT_GT(f.tau_B, tau_c / 3);
  EXPECT_LT(f.tau_B, tau_c * 3);
  EXPECT_NEAR(f.B * 0.664, std::sqrt(2 * kN * kN / tau_c), 0.2 * std::sqrt(2 * kN * kN / tau_c));
  EXPECT_LT(f.N_tau_max, tau_c);
}

TEST(AllanFit, PureRandomWalkHasKButNoWhiteRegion) {
  const double K = 1e-4;
  std::mt19937_64 rng(41);
  std::normal_distribution<double> g(0, K / std::sqrt(kFs));
  std::vector<double> y(kSamples);
  double b = 0;
  for (auto& v : y) v = (b += g(rng));
  const NoiseFit f = fit_of(y);
  EXPECT_FALSE(f.N_found);
  ASSERT_TRUE(f.K_found);
  EXPECT_NEAR(f.K, K, 0.3 * K);
}

TEST(AllanFit, EmptyOrUnusableCurve) {
  const NoiseFit none = fit_noise(std::vector<Point>{});
  EXPECT_FALSE(none.N_found);
  EXPECT_FALSE(none.K_found);
  // A constant series has sigma = 0 everywhere: nothing to fit.
  const std::vector<double> flat(1000, 3.0);
  const auto ms = cluster_sizes(flat.size(), TauGrid::Octave);
  const auto pts = overlapping_adev(flat, 1, ms);
  for (const auto& p : pts) EXPECT_EQ(p.value, 0.0);
  EXPECT_FALSE(fit_noise(pts).N_found);
}

// ---- covariance --------------------------------------------------------------

TEST(AllanCovariance, SharedWhiteComponentIsRecoveredAsR) {
  // y_i = c + e_i with c common (density Nc) and e_i private: R_12 = Nc^2,
  // R_11 = Nc^2 + N1^2.
  const double Nc = 2e-3, N1 = 1e-3, N2 = 3e-3;
  const auto c = white(kSamples, Nc * std::sqrt(kFs), 51);
  const auto e1 = white(kSamples, N1 * std::sqrt(kFs), 52);
  const auto e2 = white(kSamples, N2 * std::sqrt(kFs), 53);
  std::vector<double> y1(kSamples), y2(kSamples);
  for (std::size_t k = 0; k < kSamples; ++k) y1[k] = c[k] + e1[k], y2[k] = c[k] + e2[k] + 9.81;
  const auto ms = cluster_sizes(kSamples, TauGrid::Octave);
  const NoiseFit f1 = fit_noise(overlapping_adev(y1, kFs, ms));
  ASSERT_TRUE(f1.N_found);
  const auto r12 = white_covariance(overlapping_acov(y1, y2, kFs, ms), f1.N_tau_min, f1.N_tau_max);
  const auto r11 = white_covariance(overlapping_acov(y1, y1, kFs, ms), f1.N_tau_min, f1.N_tau_max);
  const auto r22 = white_covariance(overlapping_acov(y2, y2, kFs, ms), f1.N_tau_min, f1.N_tau_max);
  EXPECT_NEAR(r12, Nc * Nc, 0.03 * Nc * Nc);
  EXPECT_NEAR(r11, Nc * Nc + N1 * N1, 0.03 * (Nc * Nc + N1 * N1));
  EXPECT_NEAR(r22, Nc * Nc + N2 * N2, 0.03 * (Nc * Nc + N2 * N2));
  EXPECT_NEAR(r11, f1.N * f1.N, 0.03 * r11);
  EXPECT_TRUE(std::isnan(white_covariance(overlapping_acov(y1, y2, kFs, ms), 1e6, 1e7)));
}

TEST(AllanCovariance, IndependentSeriesHaveNearZeroR) {
  const auto a = white(kSamples, kN * std::sqrt(kFs), 61);
  const auto b = white(kSamples, kN * std::sqrt(kFs), 62);
  const auto ms = cluster_sizes(kSamples, TauGrid::Octave);
  const double r = white_covariance(overlapping_acov(a, b, kFs, ms), 0.01, 10);
  EXPECT_LT(std::abs(r), 0.02 * kN * kN);
}
