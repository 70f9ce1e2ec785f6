#pragma once
// Continuous-time trajectories of the body (IMU) frame with exact analytic derivatives.
#include <memory>
#include <string>

#include "vifault/core/imu.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault::sim {

/// Kinematic state of the body at one time, all exact (analytic).
struct Kinematics {
  Pose T_W_B;                    ///< body pose in world
  Vec3 v_W = Vec3::Zero();       ///< linear velocity of B in W [m/s]
  Vec3 a_W = Vec3::Zero();       ///< linear acceleration of B in W [m/s^2] (no gravity)
  Vec3 omega_B = Vec3::Zero();   ///< angular velocity of B relative to W, in B [rad/s]
  Vec3 alpha_B = Vec3::Zero();   ///< angular acceleration, in B [rad/s^2]
};

/// A C2-continuous trajectory defined on [t_begin_ns(), t_end_ns()].
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual Kinematics at(TimeNs t_ns) const = 0;
  virtual TimeNs t_begin_ns() const = 0;
  virtual TimeNs t_end_ns() const = 0;
  virtual std::string name() const = 0;
};

}  // namespace vifault::sim
