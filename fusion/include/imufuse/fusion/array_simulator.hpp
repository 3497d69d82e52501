// The simulated IMU array (SPEC §3, issue 2): per-sensor stochastic errors,
// deterministic errors, 16-bit quantisation and saturation, motion profiles,
// lever-arm kinematics and fault injection. Same seed, same output.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "imufuse/fusion/types.hpp"

namespace imufuse::fusion {

// One sensor type's error model on one sensor, per axis, SI units.
struct AxisErrors {
  Vec3 noise_density{};         // white noise N, units/sqrt(Hz)
  Vec3 bias_instability{};      // B (Allan minimum / 0.664), units
  Vec3 random_walk{};           // K, units/s/sqrt(Hz)
  Vec3 bias{};                  // constant bias, units
  Vec3 scale_error{};           // fractional: measured = (1 + s) * true
};

struct SensorModel {
  AxisErrors gyro;
  AxisErrors accel;
  Vec3 position{};              // m, array frame (lever arm); zero = at the centre
  double temp_c = 25.0;         // die temperature
};

struct MotionProfile {
  enum class Kind { Static, Constant, Oscillate };
  Kind kind = Kind::Static;
  int axis = 2;                 // 0 x, 1 y, 2 z
  double rate = 0;              // rad/s, Constant
  double amplitude = 0;         // rad/s, Oscillate
  double period_s = 4;          // Oscillate
  bool square = false;          // Oscillate: square wave instead of sine
};

// A fault on one sensor from t_s on. `channel` (0..5 in channel_index order:
// gyro x y z, accel x y z; -1 = every channel) limits Bias, Ramp and Noise to
// one channel; Dead and Stuck take the whole sensor and need -1.
struct Fault {
  enum class Kind {
    Dead,          // no measurement (valid bits clear, NaN values)
    Stuck,         // repeats its first sample at or after t_s
    Bias,          // `value` (SI units) added from t_s on: a step
    Noise,         // white noise multiplied by `value` (>= 0)
    Ramp,          // value * (t - t_s) added: `value` in SI units per second
    Step = Bias,   // the same fault by its other name: a step on `channel`
  };
  int sensor = 0;
  Kind kind = Kind::Dead;
  double value = 0;
  double t_s = 0;               // active from this time on
  int channel = -1;             // 0..5, or -1 = every channel
};

struct SimulatorConfig {
  double rate_hz = 200;
  std::uint64_t seed = 1;
  std::vector<SensorModel> sensors;     // 1..kMaxSensors
  MotionProfile profile;
  // White-noise correlation between sensors: rho for every pair, unless
  // `white_covariance[c]` is set (channel c, n x n row-major, R_ij in units^2/Hz
  // as in SPEC §2, so the per-sample covariance is R_ij * rate_hz), which then
  // overrides rho and the noise densities of that channel.
  double correlation = 0;
  std::array<std::vector<double>, kChannels> white_covariance{};
  double gyro_full_scale = 2000.0 * 3.14159265358979323846 / 180.0;  // rad/s
  double accel_full_scale = 4.0 * 9.80665;                           // m/s^2
  bool quantize = true;                 // 16-bit counts over +-full scale
  double gravity = 9.80665;             // static specific force on +z
  double bias_instability_tau_s = 100;  // Gauss-Markov correlation time of B
  std::vector<Fault> faults;
};

struct Truth {
  Vec3 gyro{};   // rad/s at the array
  Vec3 accel{};  // specific force at the array centre, m/s^2
};

class ArraySimulator {
 public:
  // Build only from a config that config_error() accepts; anything else gives
  // well-defined but meaningless output (there are no exceptions to throw).
  explicit ArraySimulator(const SimulatorConfig& config);

  // nullptr when `config` can be simulated, else a one-line reason (a string literal).
  static const char* config_error(const SimulatorConfig& config);

  // Produces sample k = 0, 1, 2, ... at t = k / rate_hz. Dead sensors have
  // their valid bits clear and NaN values; a stuck sensor repeats its first
  // sample at or after the fault time.
  void next(ArraySample& out, Truth& truth);

  const SimulatorConfig& config() const { return config_; }

 private:
  using PerChannel = std::array<double, kChannels>;

  struct Motion {
    Vec3 omega{};      // rad/s
    Vec3 omega_dot{};  // rad/s^2
    Vec3 force{};      // specific force at the centre, m/s^2
  };
  Motion motion_at(double t) const;
  void draw_noise();
  void make_sensor(int i, const Motion& motion, SensorSample& s) const;

  SimulatorConfig config_;
  int n_ = 0;
  // Per channel, a square root F of the per-sample white covariance (F F^T = r),
  // n x n row-major with row stride kMaxSensors.
  std::array<std::array<double, kMaxSensors * kMaxSensors>, kChannels> white_factor_{};
  double gm_phi_ = 0;                                 // Gauss-Markov pole
  std::array<PerChannel, kMaxSensors> gm_drive_{};    // its per-step drive sigma
  std::array<PerChannel, kMaxSensors> rw_step_{};     // K * sqrt(Ts)
  // Noise state of the current sample.
  std::array<PerChannel, kMaxSensors> white_{};
  std::array<PerChannel, kMaxSensors> gm_{};
  std::array<PerChannel, kMaxSensors> rw_{};
  std::array<double, kMaxSensors> temp_noise_{};
  std::vector<std::uint64_t> fault_start_;            // first sample index of each fault
  std::array<SensorSample, kMaxSensors> stuck_{};
  std::array<bool, kMaxSensors> stuck_captured_{};
  // Three independent streams, so that switching a drift term on or off
  // leaves the white noise (and the temperature) of every sensor unchanged.
  struct Stream {
    std::mt19937_64 engine;
    std::normal_distribution<double> normal{0.0, 1.0};
    double operator()() { return normal(engine); }
  };
  Stream white_rng_, drift_rng_, temp_rng_;
  std::uint64_t k_ = 0;
};

// The paper's Table 1 noise as sensor models: each sensor's gyro ARW per axis
// as its noise density, and its z VRW on all three accelerometer axes.
std::vector<SensorModel> paper_table1_sensors();

}  // namespace imufuse::fusion
