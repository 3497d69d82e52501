// The health of each sensor, decided per sample and channel inside the
// pipeline: which sensors may enter the fusion, and why the others may not.
// One state machine per sensor and channel (the six channels of SPEC §2):
//
//   ok ──alarm──> suspect ──S alarms──> excluded ──evidence clears──> recovering ──M good──> ok
//    └─────────<──── alarm clears ─────┘                                  │
//                                          excluded <──── alarm ─────────┘
//
// Causes (HealthReason) and what each does:
//   missing      no measurement: out in that sample (suspect); `missing_samples`
//                in a row: excluded; a shorter dropout returns to ok at once.
//   saturated    at the full-scale rail: the same, with `saturated_samples`;
//                escalated only while two other sensors are off the rail (a
//                motion beyond the range saturates them all: not a fault).
//   stuck        `stuck_samples` identical triads (one type, sensor frame):
//                excluded at once, until the data move again.
//   inconsistent the sensor disagrees with the others (below). Alarm: suspect
//                (out of the fusion at once); `suspect_samples` alarms in a
//                row: excluded; residual back under half the threshold:
//                recovering; `recover_samples` samples without an alarm: ok.
// Whatever the cause, a sensor leaves recovering only after `recover_samples`
// checked samples, except when fewer than two trusted others are left to
// check it against (then at once: output beats no output), and never after an
// inconsistency without that check.
//
// The inconsistency test. For sensor i on channel c, against the trusted set
// T (sensors ok and present), each value corrected by its learned offset o:
//   z_-i = sum_{j in T\i} z_j/r_j / sum 1/r_j,  var_-i = (sum_{j in T\i} 1/r_j)^-1
//   d = (z_i - o_i) - z_-i,   e = d / sqrt(r_i + var_-i + (kappa |m - m_slow|)^2)
// with r the per-sample variances in use (the diagonal only, also under a
// full R), at least two trusted others, kappa = `scale_tolerance`, m the
// fused triad of the sensor type and m_slow its mean over `offset_tau_s`
// (motion makes scale and cross-axis errors look like disagreement; the term
// absorbs errors up to kappa of the change).
//   mu  <- mu + a (e - mu)                      a = 1/8: the filtered residual
//   s^2 = max(c^2 v_fast, v_mu)                 c^2 = a/(2-a): var(mu) for white e
//   v_fast <- EWMA_{1/8} of (e_k - e_k-1)^2 / 2, each term clipped at 16 v_fast:
//            the residual's variance from successive differences (a bias step
//            adds one term, a noisier sensor all of them: it follows more noise
//            within ~8 samples and hardly moves for a step; the clip keeps a
//            gross error from hiding behind the variance it would create)
//   v_mu   <- EWMA_{1/1024} of (mu_k - mu_k-16)^2 / (2 (1 - (1-a)^16)) while ok
//            and quiet: the spread of mu itself, which coloured noise (the MPU's
//            DLPF) widens beyond c^2 v; from differences 16 checks apart (mu
//            forgets in ~8), so that a slow drift of the mean does not count
//   alarm |mu| > K s, clear |mu| < K s / 2, K = `inconsistency_sigma`: "how many
//   standard deviations of the filtered residual". A step of b per-sample
//   sigmas of sensor i gives e = b sqrt(r_i/(r_i + var_-i)) (0.87 b with four
//   equal sensors); at K = 7 the alarm needs |mu| > 1.81 (white noise): a
//   5 sigma step alarms in ~5 samples, a 3 sigma step in ~10, a 100 sigma
//   one in the same sample.
// Alarms count after 400 checks (2 s at 200 Hz: v_mu learns the colour) and
// checks start once the offset has 32 samples; until then a sensor is only
// screened (missing, rail, frozen).
// When several trusted sensors alarm in one sample, the worst leaves T and the
// others are checked again without it (each sensor's residual is against the
// others, so one bad sensor pulls all of them). `outlier_sigma` (off by
// default) leaves out one sample with |e| beyond it, without a state change.
// This also runs on `imufuse fuse` and the firmware: the same object.
//
// Offsets. o_i follows the disagreement of sensor i with the fused value over
// `offset_tau_s` (a running mean over the first samples), learned only while
// the sensor is ok or new. It absorbs the constant offsets between
// uncalibrated parts, far larger than their noise. Once learned (32 samples)
// the fusion uses z_i - o_i: with every sensor in the output is unchanged
// (sum w_i o_i stays 0: every update moves the offsets by their residuals
// against the fused value), and when one drops out or its weight changes the
// output does not jump by its offset (bumpless). A sensor new to a running
// array learns its offset against the others before it joins them.
//
// Adaptive noise (`adaptive_noise`). r_hat_i <- EWMA over `adaptive_tau_s` of
// (d - dbar)^2 / (1 + c^2) - var_-i, with dbar the running mean of d over ~8
// samples (so that a bias, stepped or ramped, is not taken for noise and can
// still be caught), never below the configured r (residuals between sensors
// cannot see their common-mode noise: a diagonal estimate below the
// configured value would favour exactly the correlated sensors), updated while
// the sensor is ok, two trusted others check it (three sensors or more), and
// the array is not moving faster than the scale tolerance can tell from noise.
// A sensor that becomes noisier is weighted down without being excluded, and
// back up as it recovers. The r in use follows r_hat
// only when some r_hat moved more than 10 % from it, so the weights are
// recomputed rarely (SPEC §2); the filter follows r_T as before. Channels with
// a full R (correlated sensors) are not adapted: a diagonal estimate would
// throw the correlation away.
//
// Fixed sizes, no allocation, no exceptions: this runs in the real-time cycle.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "imufuse/fusion/brain_float.hpp"
#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

struct SensorHealthConfig {
  // Readings within two 16-bit counts of +-full scale count as saturated.
  Real gyro_full_scale = 0;        // rad/s, 0 = no saturation check
  Real accel_full_scale = 0;       // m/s^2, 0 = no saturation check
  int stuck_samples = 25;          // identical triads in a row that exclude, 0 = off
  int missing_samples = 5;         // samples in a row without a measurement that exclude
  int saturated_samples = 5;       // samples in a row at the rail that exclude
  Real inconsistency_sigma = 7;    // K, standard deviations of the filtered residual, 0 = off
  int suspect_samples = 3;         // alarms in a row that turn suspect into excluded
  int recover_samples = 200;       // checked samples from recovering back to ok
  Real outlier_sigma = 0;          // |e| beyond this leaves out that one sample, 0 = off
  Real offset_tau_s = 30;          // time constant of the learned offsets, s
  Real scale_tolerance = 0.03;     // kappa: relative disagreement under motion, 0..1
  bool adaptive_noise = true;      // learn each sensor's noise online
  Real adaptive_tau_s = 2;         // time constant of the noise estimate, s
};

enum class HealthState : std::uint8_t { Ok, Suspect, Excluded, Recovering };
enum class HealthReason : std::uint8_t { None, Missing, Saturated, Stuck, Inconsistent };

const char* health_state_name(HealthState s);    // "ok", "suspect", "excluded", "recovering"
const char* health_reason_name(HealthReason r);  // "none", "missing", "saturated", "stuck", "inconsistent"

// Channel-samples and transitions, summed over a sensor's six channels.
struct HealthCounters {
  // Samples left out of a channel, by cause (each counted under one cause).
  std::uint64_t missing = 0;       // no measurement
  std::uint64_t saturated = 0;     // at the rail
  std::uint64_t stuck = 0;         // frozen triad
  std::uint64_t inconsistent = 0;  // suspect or excluded for disagreeing with the others
  std::uint64_t outlier = 0;       // one sample beyond outlier_sigma
  std::uint64_t recovering = 0;    // data fine, waiting out recover_samples
  // Transitions of the channel state machines.
  std::uint64_t suspected = 0;     // ok -> suspect
  std::uint64_t excluded = 0;      // -> excluded
  std::uint64_t recovered = 0;     // recovering -> ok
};

// The counters by name, one list for every place that shows them (status,
// top, the mirror).
struct NamedCounter {
  const char* name;
  std::uint64_t value;
};
inline constexpr std::size_t kHealthCounters = 9;
std::array<NamedCounter, kHealthCounters> health_counter_list(const HealthCounters& c);

// What is known about one sensor on one channel, after each process().
struct ChannelHealth {
  HealthState state = HealthState::Ok;
  HealthReason reason = HealthReason::None;  // None only while ok
  bool checked = false;          // the residual was computed this sample
  std::uint32_t samples_in_state = 0;
  Real residual_mean = 0;        // mu, the filtered normalised residual
  Real residual_variance = 0;    // s^2, its expected variance (alarm when mu^2 > K^2 s^2)
  Real offset = 0;               // o, learned offset against the others, SI units
  Real noise_variance = 0;            // r_hat, estimated per-sample variance, SI units^2
  Real noise_variance_in_use = 0;     // r in the fusion weights

  // mu / s: the filtered residual in its own standard deviations (+-K alarms).
  Real residual() const { return residual_variance > 0 ? residual_mean / std::sqrt(residual_variance) : 0; }
  // As noise densities (units/sqrt(Hz)) at sample rate fs: sqrt(r / fs).
  Real noise_density(Real fs) const { return std::sqrt(noise_variance / fs); }
  Real noise_density_in_use(Real fs) const { return std::sqrt(noise_variance_in_use / fs); }
};

struct SensorHealth {
  HealthState state = HealthState::Ok;       // the worst channel: excluded > recovering > suspect > ok
  HealthReason reason = HealthReason::None;  // that channel's reason
  std::uint8_t used = 0;                     // channels in the fusion this sample
  HealthCounters counters{};
  std::array<ChannelHealth, kChannels> channel{};
};

// Per-sample variance of each sensor and channel, r_ii = N_i^2 fs.
using SensorVariances = std::array<std::array<Real, kChannels>, kMaxSensors>;

class SensorHealthModel {
 public:
  static constexpr int kMuLag = 16;  // v_mu is learned from mu_k - mu_k-16

  // Checks a config; nullptr when fine, else a one-line reason (a literal).
  static const char* config_error(const SensorHealthConfig& config);

  // r: configured per-sample variances; full[c]: channel c has a full R (no
  // adaptation). Call only with a config that config_error() accepts.
  void configure(const SensorHealthConfig& config, int n_sensors, Real fs, const SensorVariances& r,
                 const std::array<bool, kChannels>& full);
  void reset();
  // Forgets what was learned about one sensor (offsets, residuals, state) but
  // its noise: it is learned again from the next samples as if new.
  void readmit(int sensor);

  // Before calibration, on sensor i's own readings (rails and freezing are
  // properties of the part): bits of the raw channels that are usable, and of
  // those at the rail or frozen.
  struct Screen {
    std::uint8_t usable = 0;
    std::uint8_t saturated = 0;
    std::uint8_t stuck = 0;
  };
  Screen screen(int sensor, const SensorSample& raw);

  // After calibration, per sensor: the channels (array frame) with a
  // measurement, and of those the ones at the rail or frozen.
  void observe(int sensor, std::uint8_t present, std::uint8_t saturated, std::uint8_t stuck);

  // Decides the channels of one sensor type from the calibrated samples:
  // admit[c] is the set to fuse, corrected(c) its inputs (each value less its
  // sensor's offset once that is learned). Returns the channels whose noise
  // in use changed: push variances(c) into the fusion before fusing them.
  std::uint8_t evaluate(SensorType type, const ArraySample& calibrated,
                        std::array<std::uint32_t, kChannels>& admit);
  const Real* corrected(int c) const { return fuse_z_[c].data(); }
  // After fusing channel c over `mask` with `weights` (ChannelFusion's) into
  // `fused`: the offsets learn from the fused value. Skip when nothing was
  // fused.
  void learn(int c, const std::array<Real, kMaxSensors>& weights, std::uint32_t mask, Real fused);
  // Per-sample variances in use on channel c (n_sensors entries).
  const Real* variances(int c) const { return r_use_[c].data(); }

  const SensorHealth& health(int sensor) const { return health_[sensor]; }

 private:
  enum class Condition : std::uint8_t { Present, Missing, Saturated, Stuck };
  struct Track {  // one sensor on one channel, beyond what ChannelHealth shows
    // Samples in a row missing or at the rail (run_of says which: one ends
    // the other), and in the state: alarms while suspect, good checks while
    // recovering (enter() starts it again).
    std::uint32_t condition_run = 0, state_run = 0;
    std::uint32_t learned = 0;  // offset updates so far (saturating)
    std::uint32_t checks = 0;   // residual updates so far (saturating)
    Real v_fast = 1, v_mu = 0, e_prev = 0;
    Real d_mean = 0;    // running mean of d (rate kAlpha), for the noise estimate
    // The last values of mu, a ring; in 16 bits (0.4 % steps), which is
    // what lets the firmware's 24 of them fit its RAM.
    std::array<BrainFloat, kMuLag> mu_history{};
    std::uint8_t mu_next = 0;
    bool have_prev = false;
    Condition run_of = Condition::Present;
  };
  struct Cache {  // leave-one-out constants for one trusted set and one r
    std::uint32_t mask = 0;
    std::uint32_t version = 0;  // 0 = invalid
    Real inv_info = 0;                       // (sum_T 1/r)^-1
    std::array<Real, kMaxSensors> var_loo{};    // var_-i
    // d = z_i - z_-i = (z_i - z_T) g_i, g_i = (sum_T 1/r) var_-i (1 outside
    // T): one subtraction and one product a sensor instead of taking each
    // one out of the sum.
    std::array<Real, kMaxSensors> gain{};
    std::array<Real, kMaxSensors> inv_sd{};     // 1/sqrt(r_i + var_-i)
  };

  void enter(int i, int c, HealthState s, HealthReason r);
  void apply_condition(int i, int c, std::uint32_t present);
  std::uint32_t initial_trusted(int c, std::uint32_t present) const;
  const Cache& refresh(int c, std::uint32_t trusted);
  Real trusted_mean(int c, std::uint32_t trusted, const Cache& k) const;
  std::uint32_t decide(int c, std::uint32_t present, std::uint32_t trusted, Real z_trusted, Real motion2);
  bool push_noise(int c);
  void summarise(int i);

  SensorHealthConfig config_{};
  int n_ = 0;
  Real fs_ = 200;
  Real alarm2_ = 0, clear2_ = 0;            // K^2, (K/2)^2
  Real offset_alpha_ = 0, adapt_alpha_ = 0;
  std::uint32_t mean_samples_ = 1;          // 1 / offset_alpha_: a running mean until then
  bool checking_ = false;                   // any residual test or adaptation on
  bool alarms_ = false, outliers_ = false;  // K > 0, outlier_sigma > 0
  std::uint32_t changed_ = 0;               // sensors whose state changed: summarise them
  std::array<bool, kChannels> full_{};
  SensorVariances r_config_{};
  std::array<std::array<Real, kMaxSensors>, kChannels> r_use_{};
  std::array<std::array<Real, kMaxSensors>, kChannels> inv_r_{};
  std::array<std::uint32_t, kChannels> r_version_{};
  std::array<Cache, kChannels> cache_{};
  std::array<std::array<Track, kChannels>, kMaxSensors> track_{};
  std::array<std::array<Condition, kChannels>, kMaxSensors> condition_{};
  std::array<std::uint32_t, kChannels> learners_{};  // sensors whose offset learn() updates
  std::array<Real, kChannels> slow_mean_{};          // m_slow per channel
  std::array<std::uint32_t, kChannels> slow_count_{};
  std::array<std::array<Real, kMaxSensors>, kChannels> z_{};         // z - o, for the checks
  std::array<std::array<Real, kMaxSensors>, kChannels> fuse_z_{};    // z - o once learned, for the fusion
  // Stuck detection, sensor frame: per sensor and type the last triad and its run.
  std::array<std::array<Vec3, 2>, kMaxSensors> last_{};
  std::array<std::array<int, 2>, kMaxSensors> repeats_{};
  std::array<SensorHealth, kMaxSensors> health_{};
};

}  // namespace imufuse::fusion
