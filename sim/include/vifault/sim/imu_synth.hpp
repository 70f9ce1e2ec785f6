#pragma once
// IMU synthesis from a Trajectory: ideal specific force and angular rate, then the sensor model
//   omega_m = M_g omega_B + b_g + n_g,   a_m = M_a a_B + b_a + n_a,
// with a_B = R_W_B^T (a_W - g_W), M = I + diag(scale) + off-diagonal misalignment, biases as
// random walks from a turn-on value, white noise from Kalibr's continuous densities
// (sigma_d = sigma_c / sqrt(dt), random-walk step sigma_c * sqrt(dt)), then optional
// saturation and quantization.
#include <array>
#include <cstdint>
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
  double rate_hz = 200.0;
  ImuNoise noise;  ///< EuRoC ADIS16448 densities by default
  bool white_noise = true;  ///< false: no white noise
  bool bias_walk = true;    ///< false: biases stay at their turn-on values
  TriadModel gyro;
  TriadModel accel;
};

/// IMU samples and ground truth at the IMU times t_ns = t0_ns + k * dt_ns (k = 0..n-1), the
/// trajectory evaluated at traj_t0_ns + k * dt_ns.
struct ImuSynthesis {
  std::vector<ImuSample> imu;
  std::vector<GroundTruthState> groundtruth;  ///< true pose, velocity and biases per sample
};

/// IMU sample period [ns] for a rate: round(1e9 / rate_hz).
TimeNs imu_period_ns(double rate_hz);

/// Noise streams are Rng::stream(noise_seed, "imu.gyro_noise" | "imu.accel_noise" |
/// "imu.gyro_bias_walk" | "imu.accel_bias_walk" | "imu.gyro_turn_on" | "imu.accel_turn_on").
ImuSynthesis synthesize_imu(const Trajectory& traj, const ImuModel& model,
                            std::uint64_t noise_seed, TimeNs t0_ns, std::size_t n,
                            bool with_groundtruth = true);

/// Ideal (noise-free, bias-free) IMU sample of kinematics k.
ImuSample ideal_imu(const Kinematics& k, TimeNs t_ns);

}  // namespace vifault::sim
