// Octave-grid Allan sums from cluster sums. With A_m(k) the sum of m
// mean-removed samples from k on, the phase's second difference at m is
// A_m(k + m) - A_m(k), and A_2m(k) = A_m(k) + A_m(k + m). So one array,
// updated in place level by level, holds each level's cluster sums in turn:
// per sample and level, two loads, one store and four flops, and the record
// goes through memory three times in all (read, written, gathered), where
// the phase loop streams ~26 copies of it (x[k + 2^j] for every j).
//
// Stage 1 (m < kStride): every level in one sweep. Level l trails level l-1
// by 2^l samples (it needs A at k + 2^l, which level l-1 has just written),
// so a stretch of the array is loaded once and stays in L2 while all the
// levels pass over it.
// Stage 2 (m >= kStride = S): writing k = qS + r, A_2^j(qS + r) sums A_S over
// the same residue r only, so each residue is an octave problem of its own on
// ~N/S values. kLanes neighbouring residues (one cache line per q) are
// gathered into a buffer that fits in L2 and taken through every remaining
// level there.
//
// The rounding: each A_m is a sum tree of depth log2(m) over samples of the
// noise's size, and the block sums are added compensated per level, so the
// result matches the definition to ~1e-15 (tests/unit/test_allan.cpp).
#include "allan_octave.hpp"

#include <algorithm>
#include <cstring>

#include "compensated_sum.hpp"

namespace imufuse::fusion::allan::detail {
namespace {

constexpr unsigned kStage1Levels = 13;                              // m = 1 .. 4096
constexpr std::size_t kStride = std::size_t{1} << kStage1Levels;  // S = 8192
// Samples per level per wavefront step: the sweep's working set is about
// 2 S + kBlock doubles (200 KB).
constexpr std::size_t kBlock = 4096;
// Residues per stage-2 group: 8 doubles, one cache line of each row q. The
// group's buffer is N / S * 64 bytes: 135 KB for a day at 200 Hz.
constexpr std::size_t kLanes = 8;
// How many rows ahead the gather asks for.
constexpr std::size_t kPrefetchRows = 16;

// Four doubles as one vector (GCC and Clang vector extension): one AVX
// register, or two SSE2 / NEON ones where that is all there is.
// Passed by reference only: by value, a 32-byte vector's ABI depends on
// whether AVX is enabled.
typedef double Quad __attribute__((vector_size(32)));
inline void load_quad(Quad& v, const double* p) { std::memcpy(&v, p, sizeof v); }
inline void store_quad(double* p, const Quad& v) { std::memcpy(p, &v, sizeof v); }
inline double lanes_sum(const Quad& a) { return (a[0] + a[1]) + (a[2] + a[3]); }

// The two inner loops are built twice on x86-64, for AVX2 and for the
// baseline, and the loader picks one (GCC's and Clang's target_clones).
// Not under the sanitizers, whose runtimes are not up yet when the loader
// runs the resolver.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define IMUFUSE_NO_CLONES
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define IMUFUSE_NO_CLONES
#endif
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(IMUFUSE_NO_CLONES)
#define IMUFUSE_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define IMUFUSE_VECTOR_CLONES
#endif

// One level over lo <= k < hi: returns the sum of (w[k+m] - w[k])^2 and
// leaves w[k] += w[k+m], the next level's cluster sums. In increasing k each
// w[k+m] is read before it is overwritten; within a step all the loads come
// before the stores, which keeps that true for m = 1.
IMUFUSE_VECTOR_CLONES
double level_pass(double* w, std::size_t m, std::size_t lo, std::size_t hi) {
  Quad s0 = {0, 0, 0, 0}, s1 = {0, 0, 0, 0};
  std::size_t k = lo;
  for (; k + 8 <= hi; k += 8) {
    Quad a0, a1, b0, b1;
    load_quad(a0, w + k), load_quad(a1, w + k + 4);
    load_quad(b0, w + k + m), load_quad(b1, w + k + m + 4);
    const Quad d0 = b0 - a0, d1 = b1 - a1;
    s0 += d0 * d0;
    s1 += d1 * d1;
    store_quad(w + k, a0 + b0);
    store_quad(w + k + 4, a1 + b1);
  }
  double tail = 0;
  for (; k < hi; ++k) {
    const double d = w[k + m] - w[k];
    tail += d * d;
    w[k] += w[k + m];
  }
  return (lanes_sum(s0) + lanes_sum(s1)) + tail;
}

// Level 0 straight from the samples: the mean comes off as they are read,
// so there is no separate pass to centre them. w[k] = A_2(k) for lo <= k < hi.
IMUFUSE_VECTOR_CLONES
double first_level_pass(const double* y, double mean, double* w, std::size_t lo, std::size_t hi) {
  const Quad mu = {mean, mean, mean, mean};
  Quad s0 = {0, 0, 0, 0};
  std::size_t k = lo;
  for (; k + 4 <= hi; k += 4) {
    Quad a, b;
    load_quad(a, y + k), load_quad(b, y + k + 1);
    a -= mu, b -= mu;
    const Quad d = b - a;
    s0 += d * d;
    store_quad(w + k, a + b);
  }
  double tail = 0;
  for (; k < hi; ++k) {
    const double a = y[k] - mean, b = y[k + 1] - mean;
    tail += (b - a) * (b - a);
    w[k] = a + b;
  }
  return lanes_sum(s0) + tail;
}

// Levels 0 .. levels-1, each 2^l <= n / 2. Level l has terms k < n - 2^(l+1) + 1
// and trails level 0 by 2^(l+1) - 2 samples, so every level ends at the same
// step, t = n - 1.
void stage1(const double* y, double mean, double* w, std::size_t n, unsigned levels, Compensated* acc) {
  for (std::size_t t = 0; t + 1 < n; t += kBlock) {
    acc[0].add(first_level_pass(y, mean, w, t, std::min(n - 1, t + kBlock)));
    for (unsigned l = 1; l < levels; ++l) {
      const std::size_t m = std::size_t{1} << l;
      const std::size_t lag = 2 * m - 2, end = n - 2 * m + 1;
      if (t + kBlock <= lag) break;  // this level and those above have not started
      const std::size_t lo = t > lag ? t - lag : 0;
      const std::size_t hi = std::min(end, t + kBlock - lag);
      if (lo < hi) acc[l].add(level_pass(w, m, lo, hi));
    }
  }
}

// One level of a stage-2 group: row q of `buf` is lanes r0 .. r0+7 of
// A(qS + r), the partner row is h = m / S rows on, and lane g has terms[g]
// terms (non-increasing in g). Same update as level_pass.
IMUFUSE_VECTOR_CLONES
double group_level(double* buf, std::size_t h, const std::size_t (&terms)[kLanes]) {
  const std::size_t off = h * kLanes;
  Quad s0 = {0, 0, 0, 0}, s1 = {0, 0, 0, 0};
  const std::size_t every = terms[kLanes - 1];
  for (std::size_t q = 0; q < every; ++q) {
    double* x = buf + q * kLanes;
    Quad a0, a1, b0, b1;
    load_quad(a0, x), load_quad(a1, x + 4);
    load_quad(b0, x + off), load_quad(b1, x + off + 4);
    const Quad d0 = b0 - a0, d1 = b1 - a1;
    s0 += d0 * d0;
    s1 += d1 * d1;
    store_quad(x, a0 + b0);
    store_quad(x + 4, a1 + b1);
  }
  double tail = 0;
  for (std::size_t g = 0; g < kLanes; ++g)
    for (std::size_t q = every; q < terms[g]; ++q) {
      double* x = buf + q * kLanes + g;
      const double d = x[off] - x[0];
      tail += d * d;
      x[0] += x[off];
    }
  return (lanes_sum(s0) + lanes_sum(s1)) + tail;
}

// Levels kStage1Levels .. top, on w[k] = A_S(k) for k <= n - S.
void stage2(const double* w, std::size_t n, unsigned top, Compensated* acc) {
  const std::size_t last = n - kStride;
  std::vector<double> buf;
  for (std::size_t r0 = 0; r0 < kStride && r0 <= last; r0 += kLanes) {
    const std::size_t rows = (last - r0) / kStride + 1;
    buf.resize(rows * kLanes);
    for (std::size_t q = 0; q < rows; ++q) {
      const std::size_t k = q * kStride + r0;
      double* row = buf.data() + q * kLanes;
      // Rows are 64 KB apart, too far for the hardware to see the pattern.
      if (q + kPrefetchRows < rows) __builtin_prefetch(w + k + kPrefetchRows * kStride);
      if (k + kLanes - 1 <= last) {
        std::memcpy(row, w + k, sizeof(double) * kLanes);
      } else {
        for (std::size_t g = 0; g < kLanes; ++g) row[g] = k + g <= last ? w[k + g] : 0.0;
      }
    }
    for (unsigned j = kStage1Levels; j <= top; ++j) {
      const std::size_t m = std::size_t{1} << j;
      if (n < 2 * m + r0) break;  // no lane of this group has a term here or above
      std::size_t terms[kLanes];
      for (std::size_t g = 0; g < kLanes; ++g)
        terms[g] = n >= 2 * m + r0 + g ? (n - 2 * m - r0 - g) / kStride + 1 : 0;
      acc[j].add(group_level(buf.data(), m / kStride, terms));
    }
  }
}

}  // namespace

std::vector<double> octave_square_sums(std::span<const double> y, double mean, unsigned top,
                                       std::span<double> work) {
  const std::size_t n = y.size();
  std::vector<double> out(top + 1, 0.0);
  unsigned levels = 0;  // levels with terms: 2^l <= n / 2
  while (levels <= top && levels < 63 && (std::size_t{2} << levels) <= n) ++levels;
  if (levels == 0 || work.size() < n) return out;
  std::vector<Compensated> acc(levels);
  stage1(y.data(), mean, work.data(), n, std::min(levels, kStage1Levels), acc.data());
  if (levels > kStage1Levels) stage2(work.data(), n, levels - 1, acc.data());
  for (unsigned l = 0; l < levels; ++l) out[l] = acc[l].sum;
  return out;
}

}  // namespace imufuse::fusion::allan::detail
