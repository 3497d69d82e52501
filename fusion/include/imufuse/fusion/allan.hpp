// Overlapping Allan deviation and Allan covariance (SPEC §2), and the IEEE 952
// noise-term fits read off the curve. Off the per-sample path: allocates.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace imufuse::fusion::allan {

enum class TauGrid { Octave, Decade, All };

// Cluster sizes m for n rate samples, 1 <= m <= floor((n-1)/2).
// Octave: 1, 2, 4, ...; decade: 1, 2, 4, 10, 20, 40, ... (Stable32's and
// allantools' decade grid); all: every m.
std::vector<std::size_t> cluster_sizes(std::size_t n, TauGrid grid);

struct Point {
  double tau_s = 0;        // m / fs
  std::size_t m = 0;       // cluster size in samples
  std::size_t terms = 0;   // N - 2m + 1
  double value = 0;        // adev (for overlapping_adev) or covariance (for overlapping_acov)
};

// sigma(tau) over the cluster sizes `ms` (those with terms < 1 are skipped).
// Exact to rounding on data with a large mean (the mean is removed and the
// phase is accumulated with compensated summation). O(N) per tau; when every
// m is a power of two, from in-place cluster sums instead of the phase,
// which is faster (bench_allan).
std::vector<Point> overlapping_adev(std::span<const double> y, double fs,
                                    std::span<const std::size_t> ms);
// The same with its work array in `work`, at least y.size() + 1 doubles,
// overwritten: the array is as large as the record (138 MB for a day at
// 200 Hz), and a caller analysing many columns can give each thread one
// rather than have the system map and clear a new one for each column.
std::vector<Point> overlapping_adev(std::span<const double> y, double fs,
                                    std::span<const std::size_t> ms, std::span<double> work);

// Allan covariance sigma_ij^2(tau) between two equally long rate series
// (Vaccaro & Zaki 2017): in the white region R_ij ~= value * tau.
std::vector<Point> overlapping_acov(std::span<const double> yi, std::span<const double> yj,
                                    double fs, std::span<const std::size_t> ms);

// The mean-removed phase of a rate series, x[0] = 0 and N + 1 values in units
// of samples: what the functions above build internally. A full R matrix
// builds each series' phase once instead of once per pair.
struct Phase {
  std::vector<double> x;
  std::size_t samples() const { return x.empty() ? 0 : x.size() - 1; }
};
Phase phase_of(std::span<const double> y);
std::vector<Point> overlapping_acov(const Phase& xi, const Phase& xj, double fs,
                                    std::span<const std::size_t> ms);

struct NoiseFit {
  // Noise density N (units/sqrt(Hz), e.g. rad/s/sqrt(Hz)): -1/2 line read at tau = 1 s.
  // When !N_found (no -1/2 region), N is an upper bound: min sigma*sqrt(tau).
  double N = 0;
  bool N_found = false;
  // Bias instability B = min sigma / 0.664, and the tau of that minimum
  // (searched from the white region on: a filtered curve dips below it).
  double B = 0;
  double tau_B = 0;
  // Rate random walk K (units/s/sqrt(Hz)): +1/2 line read at tau = 3 s.
  // When !K_found (no +1/2 region), K is an upper bound: the largest K whose
  // +1/2 line stays under the curve.
  double K = 0;
  bool K_found = false;
  // The tau range used for the N fit.
  double N_tau_min = 0, N_tau_max = 0;
};

// Points resting on fewer clusters than this (N/m) scatter by tens of
// percent; fit_noise ignores them.
inline constexpr double kMinFitClusters = 8;

// The white region is the longest run (two points or more) of local
// log-log slopes within 0.1 of -1/2, trimmed where it still bends; K needs
// rising points past the floor that the white line cannot explain. Without
// a white region, a low-passed record shorter than ~4 filter time constants
// past its peak looks like a random walk and may report one.
// An empty curve, or one with no point on kMinFitClusters, gives a zero NoiseFit.
NoiseFit fit_noise(std::span<const Point> adev);

// R_ij (units^2/Hz) from an Allan covariance curve (or R_ii from adev values
// squared): the weighted mean of value * tau over tau_min <= tau <= tau_max,
// normally a white region from fit_noise. The weights depend only on m and
// N, so a matrix of these from one grid and range stays positive
// semi-definite. NaN when no point is in range.
double white_covariance(std::span<const Point> acov, double tau_min, double tau_max);

}  // namespace imufuse::fusion::allan
