#pragma once
// The alignment's IMU integrals between the frames of its window (dynamic_init.cpp).
#include <vector>

#include "vifault/core/imu.hpp"
#include "vifault/core/time.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// Rotation, gravity-free velocity and position integrals from t_0 (the state R = I, v = 0,
/// p = 0 there) at each of the frame times, with gyro bias bg and no accelerometer bias.
struct Preintegrated {
  Mat3 R = Mat3::Identity();
  Vec3 beta = Vec3::Zero();   ///< integral of R a_m [m/s]
  Vec3 alpha = Vec3::Zero();  ///< double integral of R a_m [m]
};

/// The integrals at each of t_frames (the first is t_0), from the samples `s`, which cover
/// [t_frames.front(), t_frames.back()].
std::vector<Preintegrated> preintegrate(const std::vector<ImuSample>& s,
                                        const std::vector<TimeNs>& t_frames, const Vec3& bg);

}  // namespace vifault::vio
