#pragma once
// Synthetic trajectories for the metrics tests.
#include <cmath>
#include <vector>

#include "vifault/core/lie.hpp"
#include "vifault/core/sequence.hpp"

namespace vifault::test {

/// A smooth 3-D trajectory with full rotations: n poses at rate_hz starting at t0_ns.
inline std::vector<StampedPose> make_trajectory(std::size_t n, double rate_hz,
                                                TimeNs t0_ns = 1'403'715'273'000'000'000LL) {
  std::vector<StampedPose> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    out[i].t_ns = t0_ns + static_cast<TimeNs>(std::llround(t * 1e9));
    out[i].T.p = Vec3(2.0 * std::cos(0.3 * t), 1.5 * std::sin(0.4 * t), 1.2 + 0.4 * std::sin(0.7 * t));
    out[i].T.q = quat_exp(Vec3(0.3 * std::sin(0.2 * t), 0.2 * std::cos(0.3 * t), 0.5 * t));
  }
  return out;
}

/// Applies T (left multiplication: a change of world frame) to every pose.
inline std::vector<StampedPose> transformed(const std::vector<StampedPose>& v, const Pose& T) {
  auto out = v;
  for (auto& sp : out) sp.T = T * sp.T;
  return out;
}

}  // namespace vifault::test
