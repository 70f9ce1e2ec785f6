#pragma once
// IMU synthesis from a Trajectory: ideal specific force and angular rate, then the sensor model
//   omega_m = M_g omega_B + b_g + n_g + v_g,   a_m = M_a a_B + b_a + n_a + v_a,
// with a_B = R_W_B^T (a_W - g_W), M = I + diag(scale) + off-diagonal misalignment, biases as
// random walks from a turn-on value, white noise from Kalibr's continuous densities
// (sigma_d = sigma_c / sqrt(dt), random-walk step sigma_c * sqrt(dt)), v an optional
// band-limited vibration per axis (ImuModel::Vibration), then optional saturation and
// quantization.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vifault/core/imu.hpp"
#include "vifault/sim/trajectory.hpp"

namespace vifault::sim {

/// Sensor model of one triad (gyro or accelerometer). Defaults: ideal apart from the noise.
struct TriadModel {
  Vec3 bias_init = Vec3::Zero();  ///< deterministic turn-on bias [rad/s] or [m/s^2]
  double turn_on_sigma = 0.0;     ///< random turn-on bias, per axis, 1 sigma (same unit)
  Vec3 scale = Vec3::Zero();      ///< scale-factor error per axis (0.001 = 1000 ppm)
  /// Off-diagonal entries of M (xy, xz, yx, yz, zx, zy) [rad, small]: axis non-orthogonality.
  std::array<double, 6> misalignment{};
  double saturation = 0.0;        ///< |x| clipped to this (0 = off)
  double resolution = 0.0;        ///< quantization step (0 = off)

  Mat3 M() const;
};

struct ImuModel {
  /// Vibration of the support the IMU rests on (machinery), per axis and independent between
  /// axes: a second-order resonator driven by unit white noise w_k,
  ///   x_k = a1 x_{k-1} + a2 x_{k-2} + w_k,  a1 = 2 r cos(theta), a2 = -r^2,
  ///   theta = 2 pi frequency_hz dt,  r = exp(-pi bandwidth_hz dt),
  /// divided by its stationary std, sqrt((1 - a2) / ((1 + a2) ((1 - a2)^2 - a1^2))), and scaled
  /// to the rms; started from its stationary distribution (no start transient). It is added to
  /// the measurement only, not to the trajectory: 0.1 m/s^2 at 25 Hz is a displacement of
  /// a / (2 pi f)^2 = 4 um, invisible in the images. Off when both rms are 0. Valid:
  /// rms >= 0, 0 < bandwidth_hz < frequency_hz < rate_hz / 2.
  struct Vibration {
    double accel_rms = 0.0;      ///< per axis [m/s^2]
    double gyro_rms = 0.0;       ///< per axis [rad/s]
    double frequency_hz = 25.0;  ///< resonance (centre) frequency [Hz]
    double bandwidth_hz = 5.0;   ///< -3 dB width of the resonance [Hz]

    bool on() const { return accel_rms != 0.0 || gyro_rms != 0.0; }
  };

  double rate_hz = 200.0;
  ImuNoise noise;  ///< EuRoC ADIS16448 densities by default
  bool white_noise = true;  ///< false: no white noise
  bool bias_walk = true;    ///< false: biases stay at their turn-on values
  TriadModel gyro;
  TriadModel accel;
  Vibration vibration;  ///< off by default
};

/// What is wrong with model.vibration at model.rate_hz, one line per problem naming its simulate
/// config key ('imu.vibration.frequency_hz', ...); empty when valid.
std::vector<std::string> vibration_problems(const ImuModel& model);

/// IMU samples and ground truth at the IMU times t_ns = t0_ns + k * dt_ns (k = 0..n-1), the
/// trajectory evaluated at traj_t0_ns + k * dt_ns.
struct ImuSynthesis {
  std::vector<ImuSample> imu;
  std::vector<GroundTruthState> groundtruth;  ///< true pose, velocity and biases per sample
};

/// IMU sample period [ns] for a rate: round(1e9 / rate_hz).
TimeNs imu_period_ns(double rate_hz);

/// Noise streams are Rng::stream(noise_seed, "imu.gyro_noise" | "imu.accel_noise" |
/// "imu.gyro_bias_walk" | "imu.accel_bias_walk" | "imu.gyro_turn_on" | "imu.accel_turn_on" |
/// "imu.vibration"); the last is drawn only with the vibration on (6 draws per sample: gyro
/// x, y, z, then accel x, y, z). Throws InputError for an invalid rate or vibration.
ImuSynthesis synthesize_imu(const Trajectory& traj, const ImuModel& model,
                            std::uint64_t noise_seed, TimeNs t0_ns, std::size_t n,
                            bool with_groundtruth = true);

/// Ideal (noise-free, bias-free) IMU sample of kinematics k.
ImuSample ideal_imu(const Kinematics& k, TimeNs t_ns);

}  // namespace vifault::sim
