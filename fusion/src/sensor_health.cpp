#include "imufuse/fusion/sensor_health.hpp"

#include <algorithm>
#include <cstdint>
#include <cmath>

#include "imufuse/fusion/inverse_sqrt.hpp"

namespace imufuse::fusion {
namespace {

// The detector's time scales, in samples: detection is specified in samples
// (SPEC §8), so these do not follow the rate.
constexpr Real kAlpha = 1.0 / 8;                  // mu, the filtered residual
constexpr Real kMuVarianceWhite = kAlpha / (2 - kAlpha);    // var(mu) / var(e) for white e
constexpr Real kFastBeta = 1.0 / 8;               // v_fast, successive differences
constexpr Real kFastClip = 16;                    // one term at most 16 v_fast: a 4 sigma difference
constexpr Real kMuBeta = 1.0 / 1024;              // v_mu, the spread of mu itself
constexpr Real power(Real x, int n) { return n == 0 ? Real(1) : x * power(x, n - 1); }
// E[(mu_k - mu_k-L)^2] = 2 var(mu) (1 - (1-a)^L) for white e.
constexpr Real kLagScale = Real(0.5) / (1 - power(1 - kAlpha, SensorHealthModel::kMuLag));
constexpr std::uint32_t kWarmSamples = 32;        // offset learned this long before any check
constexpr std::uint32_t kArmChecks = 400;         // residual checks before alarms count (v_mu learns)
constexpr Real kPushFraction = 0.1;               // r_hat this far from r in use: push it
// r_hat >= r_config: comparisons between sensors cannot see their common-mode
// (correlated) noise, so below the configured value they would be trusted
// for less than they are; above it, they tell a sensor that got noisier.
constexpr Real kFloorFraction = 1.0;
constexpr Real kMotionNegligible = 1e-3;          // motion term below this share of the variance: skip it
constexpr std::uint32_t kSaturate = 1u << 30;

constexpr std::uint32_t bit(int i) { return 1u << i; }

// Bits set in a sensor mask (at most 8 bits; no popcnt on the Cortex-M3).
constexpr int count(std::uint32_t m) {
  int n = 0;
  for (; m; m &= m - 1) ++n;
  return n;
}

int severity(HealthState s) {
  switch (s) {
    case HealthState::Ok: return 0;
    case HealthState::Suspect: return 1;
    case HealthState::Recovering: return 2;
    case HealthState::Excluded: return 3;
  }
  return 0;
}

bool finite_non_negative(Real v) { return std::isfinite(v) && v >= 0; }
bool finite_positive(Real v) { return std::isfinite(v) && v > 0; }

}  // namespace

const char* SensorHealthModel::config_error(const SensorHealthConfig& c) {
  if (!finite_non_negative(c.gyro_full_scale) || !finite_non_negative(c.accel_full_scale))
    return "full scale must be finite and >= 0";
  if (c.stuck_samples < 0) return "stuck_samples must be >= 0";
  if (c.missing_samples < 1) return "missing_samples must be >= 1";
  if (c.saturated_samples < 1) return "saturated_samples must be >= 1";
  if (c.suspect_samples < 1) return "suspect_samples must be >= 1";
  if (c.recover_samples < 0) return "recover_samples must be >= 0";
  if (!finite_non_negative(c.inconsistency_sigma)) return "inconsistency_sigma must be finite and >= 0";
  if (!finite_non_negative(c.outlier_sigma)) return "outlier_sigma must be finite and >= 0";
  if (!finite_positive(c.offset_tau_s)) return "offset_tau_s must be finite and > 0";
  if (!finite_positive(c.adaptive_tau_s)) return "adaptive_tau_s must be finite and > 0";
  if (!(c.scale_tolerance >= 0 && c.scale_tolerance <= 1)) return "scale_tolerance must be in [0, 1]";
  return nullptr;
}

void SensorHealthModel::configure(const SensorHealthConfig& config, int n_sensors, Real fs,
                                  const SensorVariances& r, const std::array<bool, kChannels>& full) {
  config_ = config;
  n_ = n_sensors;
  fs_ = fs;
  r_config_ = r;
  full_ = full;
  alarm2_ = config.inconsistency_sigma * config.inconsistency_sigma;
  clear2_ = alarm2_ / 4;
  // On when their squares are: a sigma so small that its square underflows
  // would alarm on every residual.
  alarms_ = alarm2_ > 0;
  outliers_ = config.outlier_sigma * config.outlier_sigma > 0;
  offset_alpha_ = std::min(Real(1), Real(1) / (config.offset_tau_s * fs));
  mean_samples_ = static_cast<std::uint32_t>(std::min(Real(1) / offset_alpha_, static_cast<Real>(kSaturate)));
  adapt_alpha_ = std::min(Real(1), Real(1) / (config.adaptive_tau_s * fs));
  checking_ = config.inconsistency_sigma > 0 || config.outlier_sigma > 0 || config.adaptive_noise;
  reset();
}

void SensorHealthModel::reset() {
  track_ = {};
  health_ = {};
  condition_ = {};
  cache_ = {};
  learners_ = {};
  slow_mean_ = {};
  slow_count_ = {};
  z_ = {};
  changed_ = 0;
  fuse_z_ = {};
  last_ = {};
  repeats_ = {};
  for (int c = 0; c < kChannels; ++c) {
    ++r_version_[c];
    for (int i = 0; i < kMaxSensors; ++i) {
      const Real r = i < n_ ? r_config_[i][c] : Real(1);
      r_use_[c][i] = r;
      inv_r_[c][i] = Real(1) / r;
      health_[i].channel[c].noise_variance = r;
      health_[i].channel[c].noise_variance_in_use = r;
      track_[i][c].v_mu = kMuVarianceWhite;
    }
  }
}

void SensorHealthModel::readmit(int i) {
  if (i < 0 || i >= n_) return;
  for (int c = 0; c < kChannels; ++c) {
    ChannelHealth& h = health_[i].channel[c];
    const Real r_hat = h.noise_variance, r_use = h.noise_variance_in_use;
    h = ChannelHealth{};
    h.noise_variance = r_hat;
    h.noise_variance_in_use = r_use;
    track_[i][c] = Track{};
    track_[i][c].v_mu = kMuVarianceWhite;
    cache_[c].version = 0;
  }
  repeats_[i] = {};
  summarise(i);
}

SensorHealthModel::Screen SensorHealthModel::screen(int i, const SensorSample& s) {
  Screen out;
  for (int type = 0; type < 2; ++type) {
    const Vec3& v = type == 0 ? s.gyro : s.accel;
    const std::uint8_t bits = type == 0 ? kGyroChannels : kAccelChannels;
    const bool complete = (s.valid & bits) == bits;
    // Frozen data: the same full triad again and again.
    bool stuck = false;
    if (config_.stuck_samples > 0) {
      if (complete && v == last_[i][type]) {
        if (repeats_[i][type] < config_.stuck_samples) ++repeats_[i][type];
        stuck = repeats_[i][type] >= config_.stuck_samples;
      } else {
        repeats_[i][type] = complete ? 1 : 0;  // this sample is the first of a run
        if (complete) last_[i][type] = v;
      }
    }
    const Real rail = type == 0 ? config_.gyro_full_scale : config_.accel_full_scale;
    const Real limit = rail * (1 - Real(2) / 32768);
    if (complete && !stuck &&
        (rail <= 0 || (std::abs(v[0]) < limit && std::abs(v[1]) < limit && std::abs(v[2]) < limit))) {
      out.usable |= bits;  // the usual case
      continue;
    }
    for (int axis = 0; axis < kAxes; ++axis) {
      const int c = type * kAxes + axis;
      const auto b = static_cast<std::uint8_t>(1u << c);
      if (!s.has(c)) continue;
      if (rail > 0 && std::abs(v[axis]) >= limit) {
        out.saturated |= b;
      } else if (stuck) {
        out.stuck |= b;
      } else {
        out.usable |= b;
      }
    }
  }
  return out;
}

void SensorHealthModel::observe(int i, std::uint8_t present, std::uint8_t saturated, std::uint8_t stuck) {
  for (int c = 0; c < kChannels; ++c) {
    Condition& k = condition_[i][c];
    if (!((present >> c) & 1u)) k = Condition::Missing;
    else if ((saturated >> c) & 1u) k = Condition::Saturated;
    else if ((stuck >> c) & 1u) k = Condition::Stuck;
    else k = Condition::Present;
  }
}

void SensorHealthModel::enter(int i, int c, HealthState s, HealthReason r) {
  ChannelHealth& h = health_[i].channel[c];
  HealthCounters& k = health_[i].counters;
  if (s == HealthState::Excluded && h.state != HealthState::Excluded) ++k.excluded;
  if (s == HealthState::Suspect && h.state == HealthState::Ok) ++k.suspected;
  if (s == HealthState::Ok && h.state == HealthState::Recovering) ++k.recovered;
  h.state = s;
  h.reason = s == HealthState::Ok ? HealthReason::None : r;
  h.samples_in_state = 0;
  changed_ |= bit(i);
  track_[i][c].state_run = 0;
}

// What the data themselves say, before any comparison: missing, at the rail,
// frozen, or back.
void SensorHealthModel::apply_condition(int i, int c, std::uint32_t present) {
  Track& t = track_[i][c];
  const ChannelHealth& h = health_[i].channel[c];
  HealthCounters& k = health_[i].counters;
  switch (condition_[i][c]) {
    case Condition::Missing:
      ++k.missing;
      t.condition_run = t.run_of == Condition::Missing ? t.condition_run + 1 : 1;
      t.run_of = Condition::Missing;
      t.have_prev = false;
      if (h.state == HealthState::Ok) enter(i, c, HealthState::Suspect, HealthReason::Missing);
      if (t.condition_run >= static_cast<std::uint32_t>(config_.missing_samples) && h.state != HealthState::Excluded)
        enter(i, c, HealthState::Excluded, HealthReason::Missing);
      break;
    case Condition::Saturated: {
      ++k.saturated;
      t.condition_run = t.run_of == Condition::Saturated ? t.condition_run + 1 : 1;
      t.run_of = Condition::Saturated;
      t.have_prev = false;
      if (h.state == HealthState::Ok) enter(i, c, HealthState::Suspect, HealthReason::Saturated);
      // Only a sensor alone at the rail is faulty; all of them there is motion.
      const int off_rail = count(present & ~bit(i));
      if (t.condition_run >= static_cast<std::uint32_t>(config_.saturated_samples) &&
          h.state != HealthState::Excluded && off_rail >= 2)
        enter(i, c, HealthState::Excluded, HealthReason::Saturated);
      break;
    }
    case Condition::Stuck:
      ++k.stuck;
      t.condition_run = 0;
      t.have_prev = false;
      if (h.state != HealthState::Excluded || h.reason != HealthReason::Stuck)
        enter(i, c, HealthState::Excluded, HealthReason::Stuck);
      break;
    case Condition::Present:
      t.condition_run = 0;
      if (h.state == HealthState::Suspect &&
          (h.reason == HealthReason::Missing || h.reason == HealthReason::Saturated)) {
        enter(i, c, HealthState::Ok, HealthReason::None);  // a short dropout: straight back
      } else if (h.state == HealthState::Excluded && h.reason != HealthReason::Inconsistent) {
        enter(i, c, HealthState::Recovering, h.reason);
      }
      break;
  }
}

// T: the present sensors that are ok, and of those the ones with a learned
// offset when there are any (at the start they all learn together; one new
// to a running array learns its offset against the others before it counts
// as one of them).
std::uint32_t SensorHealthModel::initial_trusted(int c, std::uint32_t present) const {
  std::uint32_t ok = 0, learned = 0;
  for (int i = 0; i < n_; ++i) {
    if (!((present >> i) & 1u) || health_[i].channel[c].state != HealthState::Ok) continue;
    ok |= bit(i);
    if (track_[i][c].learned >= kWarmSamples) learned |= bit(i);
  }
  return learned ? learned : ok;
}

const SensorHealthModel::Cache& SensorHealthModel::refresh(int c, std::uint32_t trusted) {
  Cache& k = cache_[c];
  if (k.mask == trusted && k.version == r_version_[c]) return k;
  const Real* inv_r = inv_r_[c].data();
  Real info = 0;
  for (int j = 0; j < n_; ++j)
    if ((trusted >> j) & 1u) info += inv_r[j];
  k.inv_info = info > 0 ? Real(1) / info : 0;
  for (int i = 0; i < n_; ++i) {
    Real var = k.inv_info, gain = 1;
    if ((trusted >> i) & 1u) {
      const Real rest = info - inv_r[i];
      var = rest > 0 ? Real(1) / rest : 0;
      gain = info * var;
    }
    k.var_loo[i] = var;
    k.gain[i] = gain;
    k.inv_sd[i] = inverse_sqrt(r_use_[c][i] + var);
  }
  k.mask = trusted;
  k.version = r_version_[c];
  return k;
}

// z_T, the fused value of the offset-corrected samples over `trusted`, whose
// leave-one-out constants are k.
Real SensorHealthModel::trusted_mean(int c, std::uint32_t trusted, const Cache& k) const {
  Real sum = 0;
  for (int j = 0; j < n_; ++j)
    if ((trusted >> j) & 1u) sum += z_[c][j] * inv_r_[c][j];
  return sum * k.inv_info;
}

// The residual test on one channel, the state changes it causes, and the set
// to fuse. `trusted` is T before any sensor is dropped for an alarm, and
// z_trusted its mean (trusted_mean()).
std::uint32_t SensorHealthModel::decide(int c, std::uint32_t present, std::uint32_t trusted, Real z_trusted,
                                        Real motion2) {
  Real d[kMaxSensors], e[kMaxSensors], mu[kMaxSensors], v_fast[kMaxSensors], s2[kMaxSensors];
  bool checked[kMaxSensors] = {}, alarm[kMaxSensors] = {}, outlier[kMaxSensors] = {}, clear[kMaxSensors] = {};
  bool quiet[kMaxSensors] = {};  // the motion is below the noise: the noise may learn
  const Real* z = z_[c].data();
  // Motion is known to be zero when the array is still (evaluate()): then
  // no sensor needs the motion term, and the comparisons are not made. (A
  // NaN counts as moving, so that, as before, it lets no noise estimate learn.)
  const bool moving = !(motion2 <= 0);
  const Real outlier2 = config_.outlier_sigma * config_.outlier_sigma;  // used only when outliers_
  const Cache* k = nullptr;
  std::uint32_t t_mask = trusted;
  for (;;) {
    k = &refresh(c, t_mask);
    if (!checking_) break;
    if (t_mask != trusted) z_trusted = trusted_mean(c, t_mask, *k);
    const int trusted_count = count(t_mask);
    int worst = -1;
    Real worst_ratio = 0;
    for (int i = 0; i < n_; ++i) {
      checked[i] = alarm[i] = outlier[i] = false;
      if (!((present >> i) & 1u)) continue;
      const Track& t = track_[i][c];
      const bool in = (t_mask >> i) & 1u;
      if (trusted_count - (in ? 1 : 0) < 2 || t.learned < kWarmSamples) continue;
      checked[i] = true;
      d[i] = (z[i] - z_trusted) * k->gain[i];
      Real inv_sd = k->inv_sd[i];
      quiet[i] = true;
      if (moving) {
        const Real base = r_use_[c][i] + k->var_loo[i];
        quiet[i] = motion2 <= base;
        if (motion2 > kMotionNegligible * base) inv_sd = inverse_sqrt(base + motion2);
      }
      e[i] = d[i] * inv_sd;
      const Real mu_old = health_[i].channel[c].residual_mean;
      mu[i] = mu_old + kAlpha * (e[i] - mu_old);
      v_fast[i] = t.v_fast;
      if (t.have_prev) {
        // v + b (min(diff^2 / 2, clip v) - v), as (1 - b) v + min(b diff^2 / 2, b clip v)
        const Real diff = e[i] - t.e_prev;
        v_fast[i] = (1 - kFastBeta) * t.v_fast +
                    std::min(diff * diff * (kFastBeta / 2), (kFastBeta * kFastClip) * t.v_fast);
      }
      s2[i] = std::max(kMuVarianceWhite * v_fast[i], t.v_mu);
      const Real m2 = mu[i] * mu[i];
      const Real alarm_at = alarm2_ * s2[i];
      clear[i] = !alarms_ || !(m2 >= clear2_ * s2[i]);
      const bool armed = t.checks >= kArmChecks;
      alarm[i] = armed && alarms_ && m2 > alarm_at;
      outlier[i] = armed && outliers_ && e[i] * e[i] > outlier2;
      if (in && (alarm[i] || outlier[i])) {
        const Real ratio = std::max(alarm[i] ? m2 / alarm_at : Real(0),
                                      outlier[i] ? e[i] * e[i] / outlier2 : Real(0));
        if (ratio > worst_ratio) {
          worst_ratio = ratio;
          worst = i;
        }
      }
    }
    if (worst < 0) break;
    t_mask &= ~bit(worst);  // the worst leaves T; check the others again without it
  }

  const bool adapt = config_.adaptive_noise && !full_[c];
  for (int i = 0; i < n_; ++i) {
    ChannelHealth& h = health_[i].channel[c];
    Track& t = track_[i][c];
    h.checked = checked[i];
    if (!((present >> i) & 1u)) continue;
    if (checked[i]) {
      const bool was_ok = h.state == HealthState::Ok;
      h.residual_mean = mu[i];
      h.residual_variance = s2[i];
      t.v_fast = v_fast[i];
      t.e_prev = e[i];
      t.have_prev = true;
      if (t.checks < kSaturate) ++t.checks;
      const Real lagged = mu[i] - static_cast<float>(t.mu_history[t.mu_next]);
      t.mu_history[t.mu_next] = BrainFloat(static_cast<float>(mu[i]));
      t.mu_next = static_cast<std::uint8_t>((t.mu_next + 1) % SensorHealthModel::kMuLag);
      if (was_ok && !alarm[i] && clear[i] && t.checks > static_cast<std::uint32_t>(SensorHealthModel::kMuLag))
        t.v_mu = (1 - kMuBeta) * t.v_mu + (kMuBeta * kLagScale) * (lagged * lagged);
      switch (h.state) {
        case HealthState::Ok:
          if (alarm[i]) {
            enter(i, c, HealthState::Suspect, HealthReason::Inconsistent);
            t.state_run = 1;
          }
          break;
        case HealthState::Suspect:
          if (alarm[i]) {
            if (++t.state_run >= static_cast<std::uint32_t>(config_.suspect_samples))
              enter(i, c, HealthState::Excluded, HealthReason::Inconsistent);
          } else {
            t.state_run = 0;
            if (clear[i]) enter(i, c, HealthState::Ok, HealthReason::None);
          }
          break;
        case HealthState::Excluded:
          if (clear[i]) enter(i, c, HealthState::Recovering, HealthReason::Inconsistent);
          break;
        case HealthState::Recovering:
          if (alarm[i]) {
            enter(i, c, HealthState::Excluded, HealthReason::Inconsistent);
          } else if (t.checks >= kArmChecks &&
                     ++t.state_run >= static_cast<std::uint32_t>(config_.recover_samples)) {
            enter(i, c, HealthState::Ok, HealthReason::None);
          }
          break;
      }
      if (outlier[i]) ++health_[i].counters.outlier;
      // Noise: while it is ok, in T, quiet and the motion is below the noise.
      // Around the residual's own running mean, so that a step or a ramp
      // (a bias) does not pass for noise; for white d, E[(d - mean_prev)^2]
      // = (1 + c^2) var(d).
      const Real centred = d[i] - t.d_mean;
      t.d_mean += kAlpha * centred;
      if (adapt && h.state == HealthState::Ok && ((t_mask >> i) & 1u) && !alarm[i] && !outlier[i] && quiet[i]) {
        const Real sample = centred * centred * (1 / (1 + kMuVarianceWhite)) - k->var_loo[i];
        h.noise_variance += adapt_alpha_ * (sample - h.noise_variance);
        h.noise_variance = std::max(h.noise_variance, kFloorFraction * r_config_[i][c]);
      }
    } else if (h.state == HealthState::Recovering && h.reason != HealthReason::Inconsistent) {
      if (count(t_mask & ~bit(i)) < 2) {
        enter(i, c, HealthState::Ok, HealthReason::None);  // nothing to check it against: take it
      } else if (!checking_ && ++t.state_run >= static_cast<std::uint32_t>(config_.recover_samples)) {
        enter(i, c, HealthState::Ok, HealthReason::None);  // no checks configured: wait it out
      }
    }
  }

  // Fuse T. Should nothing be left, anything not known to disagree.
  std::uint32_t admit = t_mask;
  std::uint32_t learners = t_mask;
  if (admit == 0) {
    for (int i = 0; i < n_; ++i) {
      const ChannelHealth& h = health_[i].channel[c];
      const bool disagrees = h.reason == HealthReason::Inconsistent &&
                             (h.state == HealthState::Suspect || h.state == HealthState::Excluded);
      if (((present >> i) & 1u) && !disagrees) admit |= bit(i);
    }
    learners = 0;
  } else if (checking_) {
    for (int i = 0; i < n_; ++i)  // first seen: learn the offset against T
      if (((present >> i) & 1u) && track_[i][c].learned < kWarmSamples) learners |= bit(i);
  }
  learners_[c] = checking_ ? learners : 0;

  for (int i = 0; i < n_; ++i) {
    SensorHealth& s = health_[i];
    ChannelHealth& h = s.channel[c];
    if (h.samples_in_state != UINT32_MAX) ++h.samples_in_state;  // 49 days at 1 kHz: saturate, not wrap
    const bool used = (admit >> i) & 1u;
    s.used = static_cast<std::uint8_t>(used ? s.used | (1u << c) : s.used & ~(1u << c));
    if (used || !((present >> i) & 1u) || outlier[i]) continue;
    if (h.reason == HealthReason::Inconsistent &&
        (h.state == HealthState::Suspect || h.state == HealthState::Excluded))
      ++s.counters.inconsistent;
    else if (h.state == HealthState::Recovering)
      ++s.counters.recovering;
  }
  return admit;
}

bool SensorHealthModel::push_noise(int c) {
  if (!config_.adaptive_noise || full_[c]) return false;
  bool moved = false;
  for (int i = 0; i < n_; ++i) {
    const Real r_hat = health_[i].channel[c].noise_variance;
    moved |= std::abs(r_hat - r_use_[c][i]) > kPushFraction * r_use_[c][i];
  }
  if (!moved) return false;
  for (int i = 0; i < n_; ++i) {
    ChannelHealth& h = health_[i].channel[c];
    r_use_[c][i] = h.noise_variance;
    inv_r_[c][i] = Real(1) / h.noise_variance;
    h.noise_variance_in_use = h.noise_variance;
  }
  ++r_version_[c];
  return true;
}

std::uint8_t SensorHealthModel::evaluate(SensorType type, const ArraySample& cal,
                                         std::array<std::uint32_t, kChannels>& admit) {
  const int first = static_cast<int>(type) * kAxes;
  std::array<std::uint32_t, kAxes> present{}, trusted{};
  std::array<Real, kAxes> z_trusted{};
  Real motion2 = 0;
  bool moving = config_.scale_tolerance > 0 && checking_;
  for (int a = 0; a < kAxes; ++a) {
    const int c = first + a;
    for (int i = 0; i < n_; ++i) {
      if (condition_[i][c] == Condition::Present) present[a] |= bit(i);
      const Real raw = cal.sensor[i].channel(c);
      z_[c][i] = raw - health_[i].channel[c].offset;
      fuse_z_[c][i] = track_[i][c].learned >= kWarmSamples ? z_[c][i] : raw;
    }
    for (int i = 0; i < n_; ++i) {
      const Track& t = track_[i][c];
      const bool nothing_to_do = condition_[i][c] == Condition::Present && t.condition_run == 0 &&
                                 health_[i].channel[c].state != HealthState::Suspect &&
                                 health_[i].channel[c].state != HealthState::Excluded;
      if (!nothing_to_do) apply_condition(i, c, present[a]);
    }
    trusted[a] = initial_trusted(c, present[a]);
    if (trusted[a] && checking_) z_trusted[a] = trusted_mean(c, trusted[a], refresh(c, trusted[a]));
    if (!moving) continue;
    if (!trusted[a] || slow_count_[c] == 0) {
      moving = false;
      continue;
    }
    // The fused value of this sample against its slow mean: how far the
    // array moved, which scale and cross-axis errors turn into disagreement.
    const Real dev = z_trusted[a] - slow_mean_[c];
    motion2 += dev * dev;
  }
  if (moving) motion2 *= config_.scale_tolerance * config_.scale_tolerance;
  else motion2 = 0;

  std::uint8_t changed = 0;
  for (int a = 0; a < kAxes; ++a) {
    const int c = first + a;
    admit[c] = decide(c, present[a], trusted[a], z_trusted[a], motion2);
    if (push_noise(c)) changed |= static_cast<std::uint8_t>(1u << c);
  }
  for (int i = 0; i < n_; ++i)
    if ((changed_ >> i) & 1u) summarise(i);
  changed_ = 0;
  return changed;
}

void SensorHealthModel::learn(int c, const std::array<Real, kMaxSensors>& weights, std::uint32_t mask,
                              Real fused) {
  const std::uint32_t learners = learners_[c];
  if (learners == 0) return;
  // Of the offset-corrected values, whether the fusion used them yet or not:
  // once every fused sensor's offset is learned the fusion's inputs were
  // these values, summed in the same order, so `fused` is this sum.
  bool corrected = true;
  for (int i = 0; i < n_; ++i)
    if ((mask >> i) & 1u) corrected &= track_[i][c].learned >= kWarmSamples;
  Real z_fused = fused;
  if (!corrected) {
    z_fused = 0;
    for (int i = 0; i < n_; ++i)
      if ((mask >> i) & 1u) z_fused += weights[i] * z_[c][i];
  }
  // A running mean over the first samples, then the time constant. The
  // sensors of a channel usually have the same count: one division for all.
  std::uint32_t rate_of = 0;
  Real rate = 1;
  auto mean_rate = [&](std::uint32_t samples) {  // 1 / samples while a running mean
    if (samples > mean_samples_) return offset_alpha_;
    if (samples != rate_of) {
      rate_of = samples;
      rate = Real(1) / static_cast<Real>(samples);
    }
    return rate;
  };
  for (int i = 0; i < n_; ++i) {
    if (!((learners >> i) & 1u)) continue;
    Track& t = track_[i][c];
    health_[i].channel[c].offset += mean_rate(t.learned + 1) * (z_[c][i] - z_fused);
    if (t.learned < kSaturate) ++t.learned;
  }
  if (slow_count_[c] < kSaturate) ++slow_count_[c];
  slow_mean_[c] += mean_rate(slow_count_[c]) * (z_fused - slow_mean_[c]);
}

void SensorHealthModel::summarise(int i) {
  SensorHealth& s = health_[i];
  int worst = -1;
  for (int c = 0; c < kChannels; ++c) {
    const int v = severity(s.channel[c].state);
    if (v > worst) {
      worst = v;
      s.state = s.channel[c].state;
      s.reason = s.channel[c].reason;
    }
  }
}

}  // namespace imufuse::fusion
