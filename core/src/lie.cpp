#include "vifault/core/lie.hpp"

#include <cmath>

namespace vifault {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

Quat quat_exp(const Vec3& phi) {
  const double theta = phi.norm();
  if (theta < 1e-10) {
    Quat q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  const Vec3 axis = phi / theta;
  return Quat(Eigen::AngleAxisd(theta, axis));
}

Mat3 so3_exp(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 K = skew(phi);
  if (theta < 1e-8) return Mat3::Identity() + K + 0.5 * K * K;
  return Mat3::Identity() + std::sin(theta) / theta * K +
         (1.0 - std::cos(theta)) / (theta * theta) * K * K;
}

Vec3 quat_log(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Vec3 v = q.vec();
  const double n = v.norm();
  if (n < 1e-12) return 2.0 * v;  // small angle: theta ~= 2 |v|
  const double theta = 2.0 * std::atan2(n, q.w());
  return theta / n * v;
}

Vec3 so3_log(const Mat3& R) { return quat_log(Quat(R)); }

Mat3 so3_right_jacobian(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 K = skew(phi);
  if (theta < 1e-6) return Mat3::Identity() - 0.5 * K + K * K / 6.0;
  const double t2 = theta * theta;
  return Mat3::Identity() - (1.0 - std::cos(theta)) / t2 * K +
         (theta - std::sin(theta)) / (t2 * theta) * K * K;
}

Mat3 so3_right_jacobian_inv(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 K = skew(phi);
  if (theta < 1e-6) return Mat3::Identity() + 0.5 * K + K * K / 12.0;
  const double t2 = theta * theta;
  return Mat3::Identity() + 0.5 * K +
         (1.0 / t2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * K * K;
}

Mat3 so3_left_jacobian(const Vec3& phi) { return so3_right_jacobian(-phi); }

Mat4 Pose::matrix() const {
  Mat4 T = Mat4::Identity();
  T.topLeftCorner<3, 3>() = R();
  T.topRightCorner<3, 1>() = p;
  return T;
}

Pose Pose::inverse() const {
  const Quat qi = q.conjugate();
  return Pose(qi, -(qi * p));
}

Pose Pose::operator*(const Pose& o) const { return Pose(q * o.q, q * o.p + p); }

Pose Pose::from_matrix(const Mat4& T) {
  return Pose(Mat3(T.topLeftCorner<3, 3>()), Vec3(T.topRightCorner<3, 1>()));
}

Pose se3_exp(const Vec6& xi) {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  return Pose(quat_exp(phi), so3_left_jacobian(phi) * rho);
}

Vec6 se3_log(const Pose& T) {
  const Vec3 phi = quat_log(T.q);
  // J_l^-1(phi) = J_r^-1(-phi)
  Vec6 xi;
  xi.head<3>() = so3_right_jacobian_inv(-phi) * T.p;
  xi.tail<3>() = phi;
  return xi;
}

Pose interpolate(const Pose& T0, const Pose& T1, double alpha) {
  return T0 * se3_exp(alpha * se3_log(T0.inverse() * T1));
}

double rotation_angle(const Quat& a, const Quat& b) { return quat_log(a.conjugate() * b).norm(); }

}  // namespace vifault
