// Overlapping Allan deviation / covariance from the phase (cumulative sum) of
// the rate series, and the IEEE 952 noise-term fits read off the curve.
#include "imufuse/fusion/allan.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <memory>

#include "allan_octave.hpp"
#include "compensated_sum.hpp"

namespace imufuse::fusion::allan {
namespace {

using detail::Compensated;

// Terms per plain inner sum. 2048 doubles of each of the ~25 phase streams
// of an octave grid (400 KB) stay in a core's L2 cache.
constexpr std::size_t kBlock = 2048;
// Samples per plain stretch of the phase's running sum.
constexpr std::size_t kPhaseBlock = 256;

// Summed relative to the first sample, so the terms are noise-sized even on
// a 1e7 mean; plain sums within blocks, compensated across them.
double mean_of(std::span<const double> y) {
  const double ref = y[0];
  Compensated total;
  for (std::size_t start = 0; start < y.size(); start += kBlock) {
    const std::size_t end = std::min(y.size(), start + kBlock);
    double s0 = 0, s1 = 0;
    std::size_t k = start;
    for (; k + 2 <= end; k += 2) s0 += y[k] - ref, s1 += y[k + 1] - ref;
    if (k < end) s0 += y[k] - ref;
    total.add(s0 + s1);
  }
  return ref + total.sum / static_cast<double>(y.size());
}

// Removing the mean changes no second difference (a linear phase term
// cancels) but keeps |x| small, so each stored x[k] carries as many
// significant digits of the noise as possible. The running sum is a
// compensated offset per block plus a plain sum within the block: no drift
// over 10^7 samples, and one dependent addition per sample, not Kahan's four.
// x[0 .. N], N + 1 values.
void mean_removed_phase(std::span<const double> y, double* x) {
  const double mean = mean_of(y);
  x[0] = 0;
  Compensated offset;
  for (std::size_t start = 0; start < y.size(); start += kPhaseBlock) {
    const std::size_t end = std::min(y.size(), start + kPhaseBlock);
    const double base = offset.sum, base_lo = -offset.carry;
    double local = 0;
    for (std::size_t k = start; k < end; ++k) {
      local += y[k] - mean;
      x[k + 1] = base + (local + base_lo);
    }
    offset.add(local);
  }
}

// Two doubles as one SSE2 / NEON register (GCC and Clang vector extension,
// lowered to scalars where there is none): -O2 leaves these reductions
// scalar, and packing halves the time of the inner loops.
typedef double Pair __attribute__((vector_size(16)));
inline Pair load_pair(const double* p) {
  Pair v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Second differences (c-b)-(b-a) rather than c-2b+a: neighbouring phases are
// close, so the two inner differences are nearly exact.
inline Pair second_diff(const double* x, std::size_t m, std::size_t k) {
  const Pair b = load_pair(x + k + m);
  return (load_pair(x + k + 2 * m) - b) - (b - load_pair(x + k));
}
inline double second_diff1(const double* x, std::size_t m, std::size_t k) {
  return (x[k + 2 * m] - x[k + m]) - (x[k + m] - x[k]);
}

// Sum over start <= k < end of (x[k+2m] - 2 x[k+m] + x[k])^2, in four lanes
// so that the additions do not wait on each other.
double block_sq(const double* x, std::size_t m, std::size_t start, std::size_t end) {
  Pair s0 = {0, 0}, s1 = {0, 0};
  std::size_t k = start;
  for (; k + 4 <= end; k += 4) {
    const Pair d0 = second_diff(x, m, k), d1 = second_diff(x, m, k + 2);
    s0 += d0 * d0;
    s1 += d1 * d1;
  }
  double tail = 0;
  for (; k < end; ++k) tail += second_diff1(x, m, k) * second_diff1(x, m, k);
  return ((s0[0] + s0[1]) + (s1[0] + s1[1])) + tail;
}

// The same with the second differences of two phases multiplied.
double block_cross(const double* xi, const double* xj, std::size_t m, std::size_t start,
                   std::size_t end) {
  Pair s0 = {0, 0}, s1 = {0, 0};
  std::size_t k = start;
  for (; k + 4 <= end; k += 4) {
    s0 += second_diff(xi, m, k) * second_diff(xj, m, k);
    s1 += second_diff(xi, m, k + 2) * second_diff(xj, m, k + 2);
  }
  double tail = 0;
  for (; k < end; ++k) tail += second_diff1(xi, m, k) * second_diff1(xj, m, k);
  return ((s0[0] + s0[1]) + (s1[0] + s1[1])) + tail;
}

// The points of `ms` that have terms, in the order given, values still zero.
std::vector<Point> points_with_terms(std::size_t n, double fs, std::span<const std::size_t> ms) {
  std::vector<Point> out;
  out.reserve(ms.size());
  for (std::size_t m : ms)
    if (m > 0 && 2 * m <= n) out.push_back({static_cast<double>(m) / fs, m, n - 2 * m + 1, 0});
  return out;
}

// sigma^2 from the sum of squared second phase differences in sample units.
double variance_of(double sum, const Point& p) {
  const double md = static_cast<double>(p.m);
  return sum / (2.0 * md * md * static_cast<double>(p.terms));
}

// Shared driver: `block(m, start, end)` sums squared (or crossed) second
// phase differences in sample units; the Ts^2 factors of SPEC §2 cancel
// against tau^2 = (m Ts)^2. The loop runs block by block over k and, inside,
// over every m: on an octave grid x[k + 2m] of one m is x[k + m'] of the
// next, so each stretch of the phase comes from memory once per block rather
// than three times per tau. Block sums bound the rounding of the plain inner
// sums and are added compensated, per m.
template <typename Block>
std::vector<Point> evaluate(std::size_t n, double fs, std::span<const std::size_t> ms, Block block) {
  std::vector<Point> out = points_with_terms(n, fs, ms);
  std::vector<Compensated> sums(out.size());
  std::size_t most_terms = 0;
  for (const Point& p : out) most_terms = std::max(most_terms, p.terms);
  for (std::size_t start = 0; start < most_terms; start += kBlock)
    for (std::size_t i = 0; i < out.size(); ++i)
      if (start < out[i].terms)
        sums[i].add(block(out[i].m, start, std::min(out[i].terms, start + kBlock)));
  for (std::size_t i = 0; i < out.size(); ++i) out[i].value = variance_of(sums[i].sum, out[i]);
  return out;
}

// The octave grid, or any part of it, by cluster sums (allan_octave.cpp):
// faster than the phase loop (bench_allan) and as exact. Empty when some m
// with terms is not a power of two.
std::vector<Point> octave_variances(std::span<const double> y, double fs, std::span<const std::size_t> ms,
                                    std::span<double> work) {
  std::vector<Point> out = points_with_terms(y.size(), fs, ms);
  unsigned top = 0;
  for (const Point& p : out) {
    if ((p.m & (p.m - 1)) != 0) return {};
    top = std::max(top, static_cast<unsigned>(std::countr_zero(p.m)));
  }
  if (out.empty()) return out;
  const std::vector<double> sums = detail::octave_square_sums(y, mean_of(y), top, work);
  for (Point& p : out) p.value = variance_of(sums[std::countr_zero(p.m)], p);
  return out;
}

}  // namespace

std::vector<std::size_t> cluster_sizes(std::size_t n, TauGrid grid) {
  std::vector<std::size_t> ms;
  if (n < 3) return ms;
  const std::size_t m_max = (n - 1) / 2;
  switch (grid) {
    case TauGrid::Octave:
      for (std::size_t m = 1; m <= m_max; m *= 2) ms.push_back(m);
      break;
    case TauGrid::Decade:  // 1, 2, 4 x 10^k, as Stable32 and allantools
      for (std::size_t decade = 1; decade <= m_max; decade *= 10)
        for (std::size_t f : {1, 2, 4})
          if (f * decade <= m_max) ms.push_back(f * decade);
      break;
    case TauGrid::All:
      ms.reserve(m_max);
      for (std::size_t m = 1; m <= m_max; ++m) ms.push_back(m);
      break;
  }
  return ms;
}

Phase phase_of(std::span<const double> y) {
  Phase p;
  p.x.resize(y.size() + 1);
  mean_removed_phase(y, p.x.data());
  return p;
}

std::vector<Point> overlapping_adev(std::span<const double> y, double fs,
                                    std::span<const std::size_t> ms) {
  if (y.size() < 2) return {};
  const auto work = std::make_unique_for_overwrite<double[]>(y.size() + 1);
  return overlapping_adev(y, fs, ms, {work.get(), y.size() + 1});
}

std::vector<Point> overlapping_adev(std::span<const double> y, double fs,
                                    std::span<const std::size_t> ms, std::span<double> work) {
  if (y.size() < 2) return {};
  if (work.size() < y.size() + 1) return overlapping_adev(y, fs, ms);
  std::vector<Point> pts = octave_variances(y, fs, ms, work);
  if (pts.empty()) {
    double* x = work.data();
    mean_removed_phase(y, x);
    pts = evaluate(y.size(), fs, ms, [&](std::size_t m, std::size_t start, std::size_t end) {
      return block_sq(x, m, start, end);
    });
  }
  for (auto& p : pts) p.value = std::sqrt(p.value);
  return pts;
}

std::vector<Point> overlapping_acov(const Phase& xi, const Phase& xj, double fs,
                                    std::span<const std::size_t> ms) {
  if (xi.samples() != xj.samples() || xi.samples() < 2) return {};
  return evaluate(xi.samples(), fs, ms, [&](std::size_t m, std::size_t start, std::size_t end) {
    return block_cross(xi.x.data(), xj.x.data(), m, start, end);
  });
}

std::vector<Point> overlapping_acov(std::span<const double> yi, std::span<const double> yj,
                                    double fs, std::span<const std::size_t> ms) {
  if (yi.size() != yj.size()) return {};
  return overlapping_acov(phase_of(yi), phase_of(yj), fs, ms);
}

// ---- Noise-term fits (IEEE Std 952 / El-Sheimy 2008) ------------------------
namespace {

// How far a local log-log slope may sit from -1/2 and still count as white.
constexpr double kWhiteSlopeTol = 0.1;
// ... and how far the ends of that run may sit from it beyond their scatter.
constexpr double kWhiteSlopeTrim = 0.02;
// Rate random walk: a clearly rising curve, and one the white line cannot
// explain (a white-noise estimate this many times its expectation has a
// probability around 1e-6 at kMinFitClusters).
constexpr double kRrwSlopeMin = 0.25, kRrwSlopeMax = 0.85;
constexpr double kRrwOverWhite = 2.0;
// How far the last point may dip below the one before on a rising curve.
constexpr double kRrwMaxDip = 1.25;
// Model floor on the spread of log sigma, so that the many-term points at
// short tau do not outvote the rest of the white region.
constexpr double kLogModelFloor = 0.03;

struct FitPoint {
  double tau, sigma, lt, ls;
  double weight;     // ~ 1 / var(ln sigma)
  double slope_sd;   // scatter of the local slope expected from the estimate alone
  double slope = NAN;
};

// Equivalent degrees of freedom of an overlapping estimate on white FM (the
// approximation NIST SP 1065 quotes), which is good enough to rank points.
double edf_white(double n, double m) {
  const double e = (1.5 * (n - 1) / m - 2 * (n - 2) / n) * 4 * m * m / (4 * m * m + 5);
  return std::max(e, 1.0);
}

std::vector<FitPoint> reliable_points(std::span<const Point> adev) {
  std::vector<FitPoint> pts;
  for (const Point& p : adev) {
    if (!(p.value > 0) || !std::isfinite(p.value) || !(p.tau_s > 0) || p.m == 0 || p.terms == 0)
      continue;
    const double n = static_cast<double>(p.terms + 2 * p.m - 1);
    const double m = static_cast<double>(p.m);
    if (n / m < kMinFitClusters) continue;
    const double var_est = 1 / (2 * edf_white(n, m));
    const double var = var_est + kLogModelFloor * kLogModelFloor;
    // Two neighbours ln 2 away: sd(slope) ~ sqrt(2 var) / (2 ln 2) ~ sd(ln sigma).
    pts.push_back({p.tau_s, p.value, std::log(p.tau_s), std::log(p.value), 1 / var,
                   std::sqrt(var_est)});
  }
  std::sort(pts.begin(), pts.end(), [](const FitPoint& a, const FitPoint& b) { return a.tau < b.tau; });
  // Local slope: least squares over the points within a factor 2 in tau, so
  // octave and dense grids see the same scale of curvature. Prefix sums keep
  // a dense grid (10^5 points) linear.
  const std::size_t n = pts.size();
  std::vector<double> st(n + 1, 0), ss(n + 1, 0), stt(n + 1, 0), sts(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    st[i + 1] = st[i] + pts[i].lt;
    ss[i + 1] = ss[i] + pts[i].ls;
    stt[i + 1] = stt[i] + pts[i].lt * pts[i].lt;
    sts[i + 1] = sts[i] + pts[i].lt * pts[i].ls;
  }
  const double half = std::log(2.0) * (1 + 1e-9);
  std::size_t lo = 0, hi = 0;  // window [lo, hi)
  for (std::size_t i = 0; i < n; ++i) {
    while (pts[lo].lt < pts[i].lt - half) ++lo;
    while (hi < n && pts[hi].lt <= pts[i].lt + half) ++hi;
    const double cnt = static_cast<double>(hi - lo);
    if (hi - lo < 2) continue;
    const double mt = (st[hi] - st[lo]) / cnt;
    const double sxx = (stt[hi] - stt[lo]) - cnt * mt * mt;
    const double sxy = (sts[hi] - sts[lo]) - mt * (ss[hi] - ss[lo]);
    if (sxx > 1e-12) pts[i].slope = sxy / sxx;
  }
  return pts;
}

// The white region: the run of consecutive points with slope near -1/2 that
// spans the most octaves. Taking the longest run rather than the first keeps a
// filtered curve's knee (suppressed below a few filter time constants) and a
// short quantization stretch from deciding it. Returns [first, last], or
// first > last when there is none.
std::pair<std::size_t, std::size_t> white_run(const std::vector<FitPoint>& pts) {
  std::size_t best_first = 1, best_last = 0;
  double best_span = -1, best_weight = 0;
  std::size_t i = 0;
  while (i < pts.size()) {
    if (!(std::abs(pts[i].slope + 0.5) <= kWhiteSlopeTol)) {
      ++i;
      continue;
    }
    std::size_t j = i;
    double weight = pts[i].weight;
    while (j + 1 < pts.size() && std::abs(pts[j + 1].slope + 0.5) <= kWhiteSlopeTol) weight += pts[++j].weight;
    const double span = pts[j].lt - pts[i].lt;
    if (span > best_span + 1e-9 || (std::abs(span - best_span) <= 1e-9 && weight > best_weight)) {
      best_first = i, best_last = j, best_span = span, best_weight = weight;
    }
    i = j + 1;
  }
  // Trim the ends where the curve is still bending into or out of the white
  // region by more than the scatter explains: there sigma is off the -1/2
  // line by about as much as the slope is off -1/2 (a filter's knee, a
  // flicker floor), and the many-term points near the knee would otherwise
  // pull N by several percent.
  auto bent = [&](std::size_t k) {
    return std::abs(pts[k].slope + 0.5) > std::max(kWhiteSlopeTrim, 2 * pts[k].slope_sd);
  };
  while (best_first < best_last && bent(best_first)) ++best_first;
  while (best_first < best_last && bent(best_last)) --best_last;
  // One point is no region: on its own its slope is mostly its scatter, and
  // a curve bending down from a filter's peak passes -1/2 somewhere.
  if (best_first >= best_last) return {1, 0};
  return {best_first, best_last};
}

}  // namespace

NoiseFit fit_noise(std::span<const Point> adev) {
  NoiseFit fit;
  const std::vector<FitPoint> pts = reliable_points(adev);
  if (pts.empty()) return fit;

  // N: the -1/2 line through the white region, ln sigma = ln N - ln(tau)/2.
  const auto [first, last] = white_run(pts);
  std::size_t search_from = 0;
  if (first <= last) {
    double sw = 0, swv = 0;
    for (std::size_t i = first; i <= last; ++i) {
      sw += pts[i].weight;
      swv += pts[i].weight * (pts[i].ls + 0.5 * pts[i].lt);
    }
    fit.N = std::exp(swv / sw);
    fit.N_found = true;
    fit.N_tau_min = pts[first].tau;
    fit.N_tau_max = pts[last].tau;
    // Below the white region a filtered curve dips under its own floor.
    search_from = first;
  } else {
    // White noise alone would give sigma*sqrt(tau) = N at every tau, and no
    // other term can lower the curve, so the smallest value bounds N.
    fit.N = INFINITY;
    for (const auto& p : pts) fit.N = std::min(fit.N, p.sigma * std::sqrt(p.tau));
  }

  // B: the floor of the curve from the white region on.
  std::size_t at_min = search_from;
  for (std::size_t i = search_from; i < pts.size(); ++i)
    if (pts[i].sigma < pts[at_min].sigma) at_min = i;
  fit.B = pts[at_min].sigma / 0.664;
  fit.tau_B = pts[at_min].tau;

  // K: the +1/2 line, sigma = K sqrt(tau/3), through the rising points past
  // the floor, each with its white part taken out in quadrature. Without a
  // white line to compare with, the rise must also last to the end: a
  // low-passed curve rises like a random walk below its time constant, peaks
  // and then falls (slowly: its slope is still near -0.2 at eight time
  // constants). So the highest point must be one of the last two, and a last
  // point after it no lower than scatter allows. A record that ends before
  // the filter's peak cannot tell the two apart.
  std::size_t peak = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts[i].sigma > pts[peak].sigma) peak = i;
  const bool rises_to_end = peak + 1 == pts.size() ||
                            (peak + 2 == pts.size() && pts.back().sigma * kRrwMaxDip >= pts[peak].sigma);
  double sw = 0, swv = 0;
  for (std::size_t i = at_min + 1; i < pts.size(); ++i) {
    const FitPoint& p = pts[i];
    if (!(p.slope >= kRrwSlopeMin && p.slope <= kRrwSlopeMax)) continue;
    if (!fit.N_found && !rises_to_end) continue;
    const double white2 = fit.N_found ? fit.N * fit.N / p.tau : 0.0;
    if (fit.N_found && p.sigma * p.sigma < kRrwOverWhite * kRrwOverWhite * white2) continue;
    const double rw = std::sqrt(p.sigma * p.sigma - white2);
    sw += p.weight;
    swv += p.weight * (std::log(rw) - 0.5 * std::log(p.tau / 3));
  }
  if (sw > 0) {
    fit.K = std::exp(swv / sw);
    fit.K_found = true;
  } else {
    // No +1/2 region: the largest K whose line stays under the curve.
    fit.K = INFINITY;
    for (std::size_t i = search_from; i < pts.size(); ++i)
      fit.K = std::min(fit.K, pts[i].sigma * std::sqrt(3 / pts[i].tau));
  }
  return fit;
}

double white_covariance(std::span<const Point> acov, double tau_min, double tau_max) {
  // Weights must not depend on the pair, or a matrix of these is not PSD:
  // each tau's covariance matrix is a Gram matrix and a fixed positive
  // combination of them stays one.
  double sw = 0, swv = 0;
  for (const Point& p : acov) {
    if (p.tau_s < tau_min * (1 - 1e-9) || p.tau_s > tau_max * (1 + 1e-9) || p.terms == 0) continue;
    const double n = static_cast<double>(p.terms + 2 * p.m - 1);
    const double m = static_cast<double>(p.m);
    const double w = 1 / (1 / (2 * edf_white(n, m)) + kLogModelFloor * kLogModelFloor);
    sw += w;
    swv += w * p.value * p.tau_s;
  }
  return sw > 0 ? swv / sw : NAN;
}

}  // namespace imufuse::fusion::allan
