#include "imufuse/fusion/array_simulator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "imufuse/fusion/lever_arm.hpp"

namespace imufuse::fusion {
namespace {

// Fixed capacity so the factorisation never touches the heap.
using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxSensors, kMaxSensors>;

// The Allan deviation of a first-order Gauss-Markov process of standard
// deviation s peaks at 0.6174 * s (at tau = 1.89 * T_c): the maximum over
// x = tau / T_c of (2x - 3 + 4e^-x - e^-2x) / x^2, solved numerically. IEEE 952
// reads B off that floor as sigma_min / 0.664, so s = B * 0.664 / 0.6174.
constexpr double kGaussMarkovPeakAdev = 0.6174;
constexpr double kBiasInstabilityFloor = 0.664;

// Die-temperature jitter: a few MPU-9150 temperature LSBs, enough that the
// column is not constant.
constexpr double kTempNoiseC = 0.02;
constexpr double kTempLsbPerC = 340.0;
constexpr double kTempOffsetC = 36.53;

constexpr double kMaxCount = 32767.0;
constexpr double kMinCount = -32768.0;

const AxisErrors& errors_of(const SensorModel& m, int c) { return c < kAxes ? m.gyro : m.accel; }

bool finite3(const Vec3& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

bool non_negative3(const Vec3& v) { return finite3(v) && v[0] >= 0 && v[1] >= 0 && v[2] >= 0; }

// Per-sample covariance of channel c's white noise across the sensors.
SmallMatrix white_covariance(const SimulatorConfig& cfg, int c) {
  const int n = static_cast<int>(cfg.sensors.size());
  const std::vector<double>& full = cfg.white_covariance[c];
  SmallMatrix r(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (!full.empty()) {
        r(i, j) = full[i * n + j] * cfg.rate_hz;
      } else {
        double ni = errors_of(cfg.sensors[i], c).noise_density[c % kAxes];
        double nj = errors_of(cfg.sensors[j], c).noise_density[c % kAxes];
        r(i, j) = (i == j ? 1.0 : cfg.correlation) * ni * nj * cfg.rate_hz;
      }
    }
  return r;
}

// The semidefinite cases (rho = 1, a sensor without noise) defeat LLT; LDLT
// with its pivoting still yields a valid square root there.
bool positive_semidefinite(const SmallMatrix& r) {
  Eigen::LDLT<SmallMatrix> ldlt(r);
  if (ldlt.info() != Eigen::Success) return false;
  const double scale = r.diagonal().cwiseAbs().maxCoeff();
  return ldlt.vectorD().minCoeff() >= -1e-12 * scale;
}

SmallMatrix square_root(const SmallMatrix& r) {
  Eigen::LLT<SmallMatrix> llt(r);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  Eigen::LDLT<SmallMatrix> ldlt(r);
  SmallMatrix lower = ldlt.matrixL();
  SmallMatrix f = lower * ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  // r = P^T L D L^T P, so P^T L sqrt(D) is a square root of r.
  return ldlt.transpositionsP().transpose() * f;
}

double digitise(double v, double full_scale, bool quantize) {
  if (!quantize) return std::clamp(v, -full_scale, full_scale);
  const double lsb = full_scale / 32768.0;
  // + 0.0 turns the -0 of a small negative reading into 0, as the counts have no -0.
  return std::clamp(std::round(v / lsb), kMinCount, kMaxCount) * lsb + 0.0;
}

double digitise_temp(double t) {
  return std::round((t - kTempOffsetC) * kTempLsbPerC) / kTempLsbPerC + kTempOffsetC;
}

SensorSample dead_sample() {
  SensorSample s;
  s.gyro = {kNaN, kNaN, kNaN};
  s.accel = {kNaN, kNaN, kNaN};
  s.temp = kNaN;
  s.valid = 0;
  s.temp_valid = false;
  return s;
}

const char* model_error(const SensorModel& m) {
  for (const AxisErrors* e : {&m.gyro, &m.accel}) {
    if (!non_negative3(e->noise_density)) return "noise density must be finite and >= 0";
    if (!non_negative3(e->bias_instability)) return "bias instability must be finite and >= 0";
    if (!non_negative3(e->random_walk)) return "random walk must be finite and >= 0";
    if (!finite3(e->bias)) return "bias must be finite";
    if (!finite3(e->scale_error)) return "scale error must be finite";
    for (double s : e->scale_error)
      if (s <= -1) return "scale error must be > -1";
  }
  if (!finite3(m.position)) return "position must be finite";
  if (!std::isfinite(m.temp_c)) return "temperature must be finite";
  return nullptr;
}

const char* profile_error(const MotionProfile& p) {
  if (p.axis < 0 || p.axis >= kAxes) return "profile axis must be 0, 1 or 2";
  if (!std::isfinite(p.rate) || !std::isfinite(p.amplitude)) return "profile rate must be finite";
  if (p.kind == MotionProfile::Kind::Oscillate && !(p.period_s > 0 && std::isfinite(p.period_s)))
    return "oscillation period must be > 0";
  return nullptr;
}

const char* fault_error(const Fault& f, int n) {
  if (f.sensor < 0 || f.sensor >= n) return "fault sensor index out of range";
  if (!(f.t_s >= 0) || !std::isfinite(f.t_s)) return "fault time must be finite and >= 0";
  if (!std::isfinite(f.value)) return "fault value must be finite";
  if (f.kind == Fault::Kind::Noise && f.value < 0) return "noise fault factor must be >= 0";
  if (f.channel < -1 || f.channel >= kChannels) return "fault channel must be 0..5 or -1 (every channel)";
  if ((f.kind == Fault::Kind::Dead || f.kind == Fault::Kind::Stuck) && f.channel != -1)
    return "dead and stuck faults take the whole sensor (channel -1)";
  return nullptr;
}

// A second and third engine from the same seed, decorrelated by seed_seq.
std::mt19937_64 derived_engine(std::uint64_t seed, std::uint32_t stream) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32), stream};
  return std::mt19937_64(seq);
}

}  // namespace

const char* ArraySimulator::config_error(const SimulatorConfig& cfg) {
  if (!(cfg.rate_hz > 0) || !std::isfinite(cfg.rate_hz)) return "rate must be > 0";
  const int n = static_cast<int>(cfg.sensors.size());
  if (n < 1 || n > kMaxSensors) return "number of sensors must be 1..8";
  for (const SensorModel& m : cfg.sensors)
    if (const char* e = model_error(m)) return e;
  if (const char* e = profile_error(cfg.profile)) return e;
  for (const Fault& f : cfg.faults)
    if (const char* e = fault_error(f, n)) return e;
  if (!(cfg.correlation >= -1 && cfg.correlation <= 1)) return "correlation must be in [-1, 1]";
  if (!(cfg.gyro_full_scale > 0) || !(cfg.accel_full_scale > 0) ||
      !std::isfinite(cfg.gyro_full_scale) || !std::isfinite(cfg.accel_full_scale))
    return "full scale must be > 0";
  if (!std::isfinite(cfg.gravity)) return "gravity must be finite";
  if (!(cfg.bias_instability_tau_s > 0) || !std::isfinite(cfg.bias_instability_tau_s))
    return "bias instability correlation time must be > 0";
  for (int c = 0; c < kChannels; ++c) {
    const std::vector<double>& full = cfg.white_covariance[c];
    if (!full.empty() && full.size() != static_cast<std::size_t>(n * n))
      return "white covariance must be n x n";
    SmallMatrix r = white_covariance(cfg, c);
    if (!r.allFinite()) return "white covariance must be finite";
    const double scale = r.cwiseAbs().maxCoeff();
    if ((r - r.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
      return "white covariance must be symmetric";
    if (!positive_semidefinite(r)) return "white covariance (or correlation) is not positive semidefinite";
  }
  return nullptr;
}

ArraySimulator::ArraySimulator(const SimulatorConfig& config)
    : config_(config),
      white_rng_{std::mt19937_64(config.seed)},
      drift_rng_{derived_engine(config.seed, 1)},
      temp_rng_{derived_engine(config.seed, 2)} {
  n_ = std::clamp(static_cast<int>(config_.sensors.size()), 0, kMaxSensors);
  config_.sensors.resize(n_);
  const double ts = 1.0 / config_.rate_hz;
  for (int c = 0; c < kChannels && n_ > 0; ++c) {
    SmallMatrix f = square_root(white_covariance(config_, c));
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) white_factor_[c][i * kMaxSensors + j] = f(i, j);
  }
  gm_phi_ = std::exp(-ts / config_.bias_instability_tau_s);
  const double gm_drive = std::sqrt(-std::expm1(-2 * ts / config_.bias_instability_tau_s));
  for (int i = 0; i < n_; ++i)
    for (int c = 0; c < kChannels; ++c) {
      const AxisErrors& e = errors_of(config_.sensors[i], c);
      const double sigma = e.bias_instability[c % kAxes] * kBiasInstabilityFloor / kGaussMarkovPeakAdev;
      gm_drive_[i][c] = sigma * gm_drive;
      rw_step_[i][c] = e.random_walk[c % kAxes] * std::sqrt(ts);
      // Start the bias in its stationary distribution so short runs see it too.
      if (sigma > 0) gm_[i][c] = sigma * drift_rng_();
    }
  fault_start_.reserve(config_.faults.size());
  for (const Fault& f : config_.faults)
    fault_start_.push_back(static_cast<std::uint64_t>(std::ceil(f.t_s * config_.rate_hz - 1e-6)));
}

ArraySimulator::Motion ArraySimulator::motion_at(double t) const {
  const MotionProfile& p = config_.profile;
  double w = 0, w_dot = 0, angle = 0;
  switch (p.kind) {
    case MotionProfile::Kind::Static:
      break;
    case MotionProfile::Kind::Constant:
      w = p.rate;
      angle = p.rate * t;
      break;
    case MotionProfile::Kind::Oscillate: {
      const double u = std::fmod(t, p.period_s);
      if (p.square) {
        // Ideal square wave: its derivative is zero between the edges (the
        // impulses at the edges have no sample to land on).
        const bool first_half = u < p.period_s / 2;
        w = first_half ? p.amplitude : -p.amplitude;
        angle = first_half ? p.amplitude * u : p.amplitude * (p.period_s - u);
      } else {
        const double k = 2 * std::numbers::pi / p.period_s;
        w = p.amplitude * std::sin(k * u);
        w_dot = p.amplitude * k * std::cos(k * u);
        angle = p.amplitude / k * (1 - std::cos(k * u));
      }
      break;
    }
  }
  Motion m;
  m.omega[p.axis] = w;
  m.omega_dot[p.axis] = w_dot;
  // Gravity is fixed in the world; turning about a horizontal axis rotates it
  // in the array frame (f_b = R(axis, -angle) * (0, 0, g)).
  const double g = config_.gravity;
  if (p.axis == 0) {
    m.force = {0, g * std::sin(angle), g * std::cos(angle)};
  } else if (p.axis == 1) {
    m.force = {-g * std::sin(angle), 0, g * std::cos(angle)};
  } else {
    m.force = {0, 0, g};
  }
  return m;
}

// Every random number of a sample is drawn here, in an order that faults
// never change, so a fault changes only its own sensor. Drift terms that are
// zero draw nothing: on the paper's white-noise array that is 2.7x fewer draws.
void ArraySimulator::draw_noise() {
  for (int c = 0; c < kChannels; ++c) {
    std::array<double, kMaxSensors> z{};
    for (int j = 0; j < n_; ++j) z[j] = white_rng_();
    const double* f = white_factor_[c].data();
    for (int i = 0; i < n_; ++i) {
      double sum = 0;
      for (int j = 0; j < n_; ++j) sum += f[i * kMaxSensors + j] * z[j];
      white_[i][c] = sum;
    }
  }
  for (int i = 0; i < n_; ++i)
    for (int c = 0; c < kChannels; ++c) {
      if (gm_drive_[i][c] > 0) gm_[i][c] = gm_phi_ * gm_[i][c] + gm_drive_[i][c] * drift_rng_();
      if (rw_step_[i][c] > 0) rw_[i][c] += rw_step_[i][c] * drift_rng_();
    }
  for (int i = 0; i < n_; ++i) temp_noise_[i] = temp_rng_();
}

void ArraySimulator::make_sensor(int i, const Motion& m, SensorSample& s) const {
  const SensorModel& model = config_.sensors[i];
  PerChannel white_gain, extra_bias{};
  white_gain.fill(1.0);
  for (std::size_t q = 0; q < config_.faults.size(); ++q) {
    const Fault& f = config_.faults[q];
    if (f.sensor != i || k_ < fault_start_[q]) continue;
    const double since = static_cast<double>(k_) / config_.rate_hz - f.t_s;
    for (int c = 0; c < kChannels; ++c) {
      if (f.channel >= 0 && f.channel != c) continue;
      if (f.kind == Fault::Kind::Bias) extra_bias[c] += f.value;
      if (f.kind == Fault::Kind::Ramp) extra_bias[c] += f.value * std::max(0.0, since);
      if (f.kind == Fault::Kind::Noise) white_gain[c] *= f.value;
    }
  }
  const Vec3 tangential = cross(m.omega_dot, model.position);
  const Vec3 centripetal = cross(m.omega, cross(m.omega, model.position));
  for (int c = 0; c < kChannels; ++c) {
    const int a = c % kAxes;
    const bool gyro = c < kAxes;
    const AxisErrors& e = errors_of(model, c);
    const double truth = gyro ? m.omega[a] : m.force[a] + tangential[a] + centripetal[a];
    const double v = (1 + e.scale_error[a]) * truth + e.bias[a] + gm_[i][c] + rw_[i][c] +
                     white_gain[c] * white_[i][c] + extra_bias[c];
    s.channel(c) = digitise(v, gyro ? config_.gyro_full_scale : config_.accel_full_scale,
                            config_.quantize);
  }
  s.temp = digitise_temp(model.temp_c + kTempNoiseC * temp_noise_[i]);
  s.valid = kAllChannels;
  s.temp_valid = true;
}

void ArraySimulator::next(ArraySample& out, Truth& truth) {
  const double t = static_cast<double>(k_) / config_.rate_hz;
  const Motion m = motion_at(t);
  truth.gyro = m.omega;
  truth.accel = m.force;
  draw_noise();
  out.t_ns = std::llround(t * 1e9);
  out.n_sensors = n_;
  for (int i = 0; i < n_; ++i) {
    bool dead = false, stuck = false;
    for (std::size_t q = 0; q < config_.faults.size(); ++q) {
      const Fault& f = config_.faults[q];
      if (f.sensor != i || k_ < fault_start_[q]) continue;
      dead |= f.kind == Fault::Kind::Dead;
      stuck |= f.kind == Fault::Kind::Stuck;
    }
    SensorSample& s = out.sensor[i];
    if (dead) {
      s = dead_sample();
    } else if (stuck && stuck_captured_[i]) {
      s = stuck_[i];
    } else {
      make_sensor(i, m, s);
      if (stuck) {
        stuck_[i] = s;
        stuck_captured_[i] = true;
      }
    }
  }
  for (int i = n_; i < kMaxSensors; ++i) out.sensor[i] = SensorSample{};
  ++k_;
}

std::vector<SensorModel> paper_table1_sensors() {
  // Table 1 of the paper (24 h static test): gyro ARW x, y, z in deg/sqrt(s)
  // and accelerometer z VRW in m/s^2/sqrt(s) per sensor.
  struct Row {
    double gx, gy, gz, az;
  };
  static constexpr Row kTable1[] = {
      {0.0108, 0.0107, 0.0126, 0.0048},
      {0.0095, 0.0094, 0.0087, 0.0048},
      {0.0106, 0.0111, 0.0100, 0.0046},
      {0.0103, 0.0103, 0.0108, 0.0048},
  };
  // ARW in deg/sqrt(s) is the noise density in deg/s/sqrt(Hz).
  constexpr double kDeg = std::numbers::pi / 180.0;
  std::vector<SensorModel> sensors;
  for (const Row& r : kTable1) {
    SensorModel m;
    m.gyro.noise_density = {r.gx * kDeg, r.gy * kDeg, r.gz * kDeg};
    m.accel.noise_density = {r.az, r.az, r.az};
    sensors.push_back(m);
  }
  return sensors;
}

}  // namespace imufuse::fusion
