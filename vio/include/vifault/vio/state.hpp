#pragma once
// Filter state: IMU state, SLAM landmarks, sliding window of cloned body poses, joint
// covariance. Only the state operations of the filter (vio/src/msckf/state_ops.hpp) change
// its size or its covariance.
//
// Error state (left / world-frame perturbation): R_W_B = Exp(dtheta) * R_hat, p = p_hat + dp,
// v = v_hat + dv, bg = bg_hat + dbg, ba = ba_hat + dba, time offset td = td_hat + dtd, landmark
// p_W = p_hat + dp_f. Order in the covariance: [dtheta(0..2) dp(3..5) dv(6..8) dbg(9..11)
// dba(12..14) dtd(15)], then per landmark [dp_f], then per clone [dtheta dp]. The clones come
// last so that a measurement of the window alone touches a trailing block.
//
// The time offset: a frame stamped t_cam was taken at IMU time t_cam + td. The filter
// propagates to that time and clones the pose there; the clone's dependence on td (its pose
// moves by [R w, v] dtd) enters the covariance when it is cloned, so the visual updates correct
// td through the clones (as OpenVINS does). Not estimated, td keeps its value and a zero
// variance, and the updates leave it alone.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault::vio {

/// The navigation error state (pose, velocity, biases): what the IMU propagation moves.
inline constexpr int kNavDim = 15;
/// Where each 3-vector of the navigation error state starts: [dtheta dp dv dbg dba].
inline constexpr int kErrTheta = 0;  ///< orientation (global, world frame) [rad]
inline constexpr int kErrPos = 3;    ///< position [m]
inline constexpr int kErrVel = 6;    ///< velocity [m/s]
inline constexpr int kErrBg = 9;     ///< gyro bias [rad/s]
inline constexpr int kErrBa = 12;    ///< accelerometer bias [m/s^2]
/// The leading block: navigation and the camera-IMU time offset.
inline constexpr int kImuDim = kNavDim + 1;
inline constexpr int kTimeOffsetIndex = kNavDim;
inline constexpr int kCloneDim = 6;
inline constexpr int kLandmarkDim = 3;
using Mat15 = Eigen::Matrix<double, 15, 15>;
using Vec15 = Eigen::Matrix<double, 15, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// Navigation state of the body (IMU) frame.
struct ImuState {
  TimeNs t_ns = 0;
  Quat q_W_B = Quat::Identity();
  Vec3 p_W_B = Vec3::Zero();  ///< [m]
  Vec3 v_W_B = Vec3::Zero();  ///< [m/s]
  Vec3 bg = Vec3::Zero();     ///< gyro bias [rad/s]
  Vec3 ba = Vec3::Zero();     ///< accel bias [m/s^2]
};

/// A cloned body pose at a camera time. `*_fej` hold the first estimate (the propagated value
/// when cloned) used for the measurement Jacobians.
struct Clone {
  TimeNs t_ns = 0;
  Quat q_W_B = Quat::Identity();
  Vec3 p_W_B = Vec3::Zero();
  Quat q_fej = Quat::Identity();
  Vec3 p_fej = Vec3::Zero();
  /// How the pose moves with the time offset, [R w; v] when cloned (whether td is estimated or
  /// not: the monitors' time-offset evidence uses it).
  Eigen::Matrix<double, 6, 1> td_dir = Eigen::Matrix<double, 6, 1>::Zero();
};

/// A long-lived feature kept in the state (SLAM landmark), in world coordinates. `p_fej` is the
/// value at initialization, used for the measurement Jacobians.
struct Landmark {
  std::uint64_t id = 0;
  Vec3 p_W = Vec3::Zero();  ///< [m]
  Vec3 p_fej = Vec3::Zero();
  int gate_failures = 0;    ///< consecutive frames its measurement failed the gate
};

struct FilterState {
  ImuState imu;
  /// First estimates of the IMU state at imu.t_ns (the propagated value before the update).
  Quat q_fej = Quat::Identity();
  Vec3 p_fej = Vec3::Zero();
  Vec3 v_fej = Vec3::Zero();
  double td_s = 0.0;  ///< camera-to-IMU time offset: IMU time = frame stamp + td_s [s]
  std::vector<Landmark> landmarks;
  std::vector<Clone> clones;  ///< oldest first
  Eigen::MatrixXd P;          ///< (16 + 3 * landmarks + 6 * clones) square

  int n_landmarks() const { return static_cast<int>(landmarks.size()); }
  int dim() const {
    return kImuDim + kLandmarkDim * n_landmarks() + kCloneDim * static_cast<int>(clones.size());
  }
  static int landmark_offset(int j) { return kImuDim + kLandmarkDim * j; }
  /// Offset of clone i when `n_landmarks` landmarks precede the window.
  static int clone_offset(int i, int n_landmarks) {
    return kImuDim + kLandmarkDim * n_landmarks + kCloneDim * i;
  }
  int clone_offset(int i) const { return clone_offset(i, n_landmarks()); }
  /// Index of the landmark with this id, -1 if none.
  int landmark_index(std::uint64_t id) const;
};

}  // namespace vifault::vio
