#include "motion_util.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "vifault/sim/generators.hpp"

namespace vifault::sim {

Mat3 R_level() {
  Mat3 R;
  // columns: body x, y, z expressed in W
  R.col(0) = Vec3(0.0, 0.0, 1.0);   // body x up
  R.col(1) = Vec3(0.0, -1.0, 0.0);  // body y to the right of the view
  R.col(2) = Vec3(1.0, 0.0, 0.0);   // body z (camera optical axis) forward
  return R;
}

namespace detail {

D2 sinusoid(double amplitude, double omega_rad_s, double phase, double t_s) {
  const double a = omega_rad_s * t_s + phase;
  const double s = std::sin(a), c = std::cos(a);
  return {amplitude * s, amplitude * omega_rad_s * c, -amplitude * omega_rad_s * omega_rad_s * s};
}

D2 min_jerk(double u, double T) {
  if (u <= 0.0) return {0.0, 0.0, 0.0};
  if (u >= 1.0) return {1.0, 0.0, 0.0};
  const double u2 = u * u, u3 = u2 * u;
  return {u3 * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2) / T,
          60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (T * T)};
}

void MinJerkChain::add(double t_s, double x) {
  assert(t_.empty() || t_s >= t_.back());
  t_.push_back(t_s);
  x_.push_back(x);
}

D2 MinJerkChain::eval(double t_s) const {
  if (t_.empty()) return {};
  if (t_s <= t_.front()) return {x_.front(), 0.0, 0.0};
  if (t_s >= t_.back()) return {x_.back(), 0.0, 0.0};
  const auto it = std::upper_bound(t_.begin(), t_.end(), t_s);
  const std::size_t i = static_cast<std::size_t>(it - t_.begin()) - 1;  // t_[i] <= t < t_[i+1]
  const double T = t_[i + 1] - t_[i];
  if (T <= 0.0) return {x_[i + 1], 0.0, 0.0};
  const D2 s = min_jerk((t_s - t_[i]) / T, T);
  const double dx = x_[i + 1] - x_[i];
  return {x_[i] + dx * s.f, dx * s.d1, dx * s.d2};
}

void head_orientation(const D2& yaw, const D2& pitch, const D2& roll, Mat3& R_W_B, Vec3& omega_B,
                      Vec3& alpha_B) {
  const Vec3 ez = Vec3::UnitZ();
  const Mat3 Rz = Eigen::AngleAxisd(yaw.f, ez).toRotationMatrix();
  const Mat3 Ry = Eigen::AngleAxisd(-pitch.f, Vec3::UnitY()).toRotationMatrix();
  const Mat3 Rx = Eigen::AngleAxisd(roll.f, Vec3::UnitX()).toRotationMatrix();
  R_W_B = Rz * Ry * Rx * R_level();
  // World-frame angular velocity of the Euler chain: each rate about its (moved) axis.
  const Vec3 a2 = Rz * Vec3::UnitY();        // pitch axis (rate -pitch')
  const Vec3 a3 = Rz * Ry * Vec3::UnitX();   // roll axis
  const Vec3 w1 = yaw.d1 * ez;               // angular velocity of Rz
  const Vec3 w12 = w1 - pitch.d1 * a2;       // angular velocity of Rz Ry
  const Vec3 omega_W = w12 + roll.d1 * a3;
  // d/dt a2 = w1 x a2, d/dt a3 = w12 x a3.
  const Vec3 alpha_W = yaw.d2 * ez - pitch.d2 * a2 - pitch.d1 * w1.cross(a2) + roll.d2 * a3 +
                       roll.d1 * w12.cross(a3);
  // omega_B = R^T omega_W; d/dt (R^T omega_W) = R^T alpha_W (the omega x omega term vanishes).
  omega_B = R_W_B.transpose() * omega_W;
  alpha_B = R_W_B.transpose() * alpha_W;
}

}  // namespace detail
}  // namespace vifault::sim
