#pragma once
// SO(3) / SE(3) helpers on Eigen (Hamilton quaternions). Conventions: T_A_B maps points from B
// into A; the right Jacobian Jr satisfies Exp(phi + dphi) ~= Exp(phi) Exp(Jr(phi) dphi).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vifault {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Quat = Eigen::Quaterniond;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Skew-symmetric matrix: skew(a) * b == a.cross(b).
Mat3 skew(const Vec3& v);
/// SO(3) exponential of a rotation vector [rad].
Mat3 so3_exp(const Vec3& phi);
Quat quat_exp(const Vec3& phi);
/// SO(3) logarithm; returns the rotation vector with norm in [0, pi].
Vec3 so3_log(const Mat3& R);
Vec3 quat_log(const Quat& q);
/// Right Jacobian of SO(3) and its inverse.
Mat3 so3_right_jacobian(const Vec3& phi);
Mat3 so3_right_jacobian_inv(const Vec3& phi);
/// Left Jacobian of SO(3) (used by the SE(3) exponential).
Mat3 so3_left_jacobian(const Vec3& phi);

/// A rigid transform T_A_B = (R_A_B, p_A_B). Invariant: q has unit norm.
struct Pose {
  Quat q = Quat::Identity();
  Vec3 p = Vec3::Zero();

  Pose() = default;
  Pose(const Quat& q_in, const Vec3& p_in) : q(q_in.normalized()), p(p_in) {}
  Pose(const Mat3& R, const Vec3& p_in) : q(Quat(R).normalized()), p(p_in) {}

  Mat3 R() const { return q.toRotationMatrix(); }
  Mat4 matrix() const;
  Pose inverse() const;
  Pose operator*(const Pose& o) const;
  Vec3 operator*(const Vec3& x) const { return q * x + p; }
  static Pose from_matrix(const Mat4& T);
};

/// SE(3) exponential / logarithm with twist ordering [rho (translation); phi (rotation)].
Pose se3_exp(const Vec6& xi);
Vec6 se3_log(const Pose& T);
/// Geodesic interpolation on SE(3): T0 * Exp(alpha * Log(T0^-1 T1)), alpha in [0, 1].
Pose interpolate(const Pose& T0, const Pose& T1, double alpha);
/// Rotation angle between two orientations [rad].
double rotation_angle(const Quat& a, const Quat& b);

}  // namespace vifault
