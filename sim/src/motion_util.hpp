#pragma once
// Internal helpers of the generators: scalar functions with two derivatives, minimum-jerk
// chains and the head-orientation parameterization.
#include <vector>

#include "vifault/core/lie.hpp"

namespace vifault::sim::detail {

/// A scalar function value with its first and second time derivatives.
struct D2 {
  double f = 0.0, d1 = 0.0, d2 = 0.0;
};

inline D2 operator+(const D2& a, const D2& b) { return {a.f + b.f, a.d1 + b.d1, a.d2 + b.d2}; }
inline D2 operator*(const D2& a, const D2& b) {
  return {a.f * b.f, a.d1 * b.f + a.f * b.d1, a.d2 * b.f + 2.0 * a.d1 * b.d1 + a.f * b.d2};
}
inline D2 scaled(const D2& a, double k) { return {k * a.f, k * a.d1, k * a.d2}; }
/// A * sin(w t + phase) with derivatives.
D2 sinusoid(double amplitude, double omega_rad_s, double phase, double t_s);

/// Minimum-jerk blend s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] (zero velocity and acceleration at
/// both ends), returned with derivatives with respect to t for a segment of length T.
D2 min_jerk(double u, double T);

/// A C2 function through knots (t_i, x_i): minimum-jerk between consecutive knots, constant
/// before the first and after the last. Knot times must be non-decreasing.
class MinJerkChain {
 public:
  void add(double t_s, double x);
  D2 eval(double t_s) const;
  bool empty() const { return t_.empty(); }
  double last_t() const { return t_.back(); }
  double last_x() const { return x_.back(); }

 private:
  std::vector<double> t_, x_;
};

/// Head orientation R_W_B = Rz(yaw) Ry(-pitch) Rx(roll) R_level (pitch > 0 looks up, roll about
/// the viewing direction), with omega_B and alpha_B from the angle derivatives.
void head_orientation(const D2& yaw, const D2& pitch, const D2& roll, Mat3& R_W_B, Vec3& omega_B,
                      Vec3& alpha_B);

}  // namespace vifault::sim::detail
