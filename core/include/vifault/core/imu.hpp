#pragma once
#include <vector>

#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault {

/// One IMU sample: angular rate [rad/s] and specific force [m/s^2], both in the body (IMU) frame.
struct ImuSample {
  TimeNs t_ns = 0;
  Vec3 omega_B = Vec3::Zero();
  Vec3 a_B = Vec3::Zero();
};

/// IMU noise in Kalibr's continuous convention. Discretise explicitly:
/// white sigma_d = sigma_c / sqrt(dt), random-walk step sigma_c * sqrt(dt).
struct ImuNoise {
  double gyro_noise_density = 1.6968e-4;   ///< [rad/s/sqrt(Hz)]
  double gyro_random_walk = 1.9393e-5;     ///< [rad/s^2/sqrt(Hz)]
  double accel_noise_density = 2.0e-3;     ///< [m/s^2/sqrt(Hz)]
  double accel_random_walk = 3.0e-3;       ///< [m/s^3/sqrt(Hz)]
};

/// IMU calibration as in EuRoC's imu0/sensor.yaml.
struct ImuCalib {
  Pose T_B_S;  ///< sensor in body; identity for EuRoC
  double rate_hz = 200.0;
  ImuNoise noise;
};

/// Ground-truth state of the body at one time (EuRoC state_groundtruth_estimate0 row).
struct GroundTruthState {
  TimeNs t_ns = 0;
  Pose T_W_B;
  Vec3 v_W_B = Vec3::Zero();  ///< [m/s]
  Vec3 bg = Vec3::Zero();     ///< gyro bias [rad/s]
  Vec3 ba = Vec3::Zero();     ///< accel bias [m/s^2]
};

/// Standard gravity magnitude [m/s^2]; gravity acts along -z of W.
inline constexpr double kGravity = 9.81;
inline Vec3 gravity_W() { return Vec3(0.0, 0.0, -kGravity); }

}  // namespace vifault
