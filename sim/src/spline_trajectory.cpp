// Cumulative cubic B-spline on SO(3) x R3 (Kim, Kim, Shin 1995; derivatives after Sommer et al.
// 2020, "Efficient derivative computation for cumulative B-splines on Lie groups").
#include <algorithm>
#include <cmath>

#include "vifault/core/error.hpp"
#include "vifault/sim/generators.hpp"

namespace vifault::sim {
namespace {

/// Cumulative basis B~_j(u), j = 1..3, and its first and second derivatives in u.
struct Basis {
  double b[4], d1[4], d2[4];
  explicit Basis(double u) {
    const double u2 = u * u, u3 = u2 * u;
    b[0] = 1.0, d1[0] = 0.0, d2[0] = 0.0;
    b[1] = (5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0;
    d1[1] = (3.0 - 6.0 * u + 3.0 * u2) / 6.0;
    d2[1] = (-6.0 + 6.0 * u) / 6.0;
    b[2] = (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0;
    d1[2] = (3.0 + 6.0 * u - 6.0 * u2) / 6.0;
    d2[2] = (6.0 - 12.0 * u) / 6.0;
    b[3] = u3 / 6.0;
    d1[3] = 0.5 * u2;
    d2[3] = u;
  }
};

Quat slerp_q(const Quat& a, const Quat& b, double alpha) {
  return (a * quat_exp(alpha * quat_log(a.conjugate() * b))).normalized();
}

}  // namespace

SplineTrajectory::SplineTrajectory(const std::vector<StampedPose>& poses, TimeNs knot_dt_ns,
                                   std::string source)
    : source_(std::move(source)) {
  if (poses.size() < 4)
    throw InputError(source_ + ": a spline trajectory needs at least 4 poses, got " +
                     std::to_string(poses.size()));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!poses[i].T.p.allFinite() || !poses[i].T.q.coeffs().allFinite())
      throw InputError(source_ + ": pose " + std::to_string(i) + " is not finite");
    if (i > 0 && poses[i].t_ns <= poses[i - 1].t_ns)
      throw InputError(source_ + ": timestamps must increase (pose " + std::to_string(i) + ")");
  }
  if (knot_dt_ns <= 0) {
    std::vector<TimeNs> d;
    for (std::size_t i = 1; i < poses.size(); ++i) d.push_back(poses[i].t_ns - poses[i - 1].t_ns);
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    knot_dt_ns = d[d.size() / 2];
  }
  dt_ns_ = knot_dt_ns;
  t0_ns_ = poses.front().t_ns;
  const TimeNs span = poses.back().t_ns - t0_ns_;
  const std::size_t n = static_cast<std::size_t>(span / dt_ns_) + 1;  // grid points
  if (n < 4) throw InputError(source_ + ": trajectory too short for a spline");

  // Resample onto the uniform grid (linear position, slerp rotation), then pad one control
  // point at each end by extrapolation so the spline covers [first, last] grid time.
  q_.resize(n + 2);
  p_.resize(n + 2);
  std::size_t j = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs t = t0_ns_ + static_cast<TimeNs>(k) * dt_ns_;
    while (j + 2 < poses.size() && poses[j + 1].t_ns <= t) ++j;
    const StampedPose& a = poses[j];
    const StampedPose& b = poses[j + 1];
    const double alpha = std::clamp(
        static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns), 0.0, 1.0);
    q_[k + 1] = slerp_q(a.T.q, b.T.q, alpha);
    p_[k + 1] = a.T.p + alpha * (b.T.p - a.T.p);
  }
  p_[0] = 2.0 * p_[1] - p_[2];
  q_[0] = (q_[1] * quat_exp(-quat_log(q_[1].conjugate() * q_[2]))).normalized();
  p_[n + 1] = 2.0 * p_[n] - p_[n - 1];
  q_[n + 1] = (q_[n] * quat_exp(quat_log(q_[n - 1].conjugate() * q_[n]))).normalized();
  dq_.assign(n + 2, Vec3::Zero());
  for (std::size_t k = 1; k < n + 2; ++k) dq_[k] = quat_log(q_[k - 1].conjugate() * q_[k]);
}

TimeNs SplineTrajectory::t_end_ns() const {
  return t0_ns_ + static_cast<TimeNs>(q_.size() - 3) * dt_ns_;
}

Kinematics SplineTrajectory::at(TimeNs t_ns) const {
  const std::size_t n_seg = q_.size() - 3;  // segments between grid points
  const TimeNs rel = std::clamp<TimeNs>(t_ns - t0_ns_, 0, static_cast<TimeNs>(n_seg) * dt_ns_);
  std::size_t s = static_cast<std::size_t>(rel / dt_ns_);
  if (s >= n_seg) s = n_seg - 1;
  const double u =
      static_cast<double>(rel - static_cast<TimeNs>(s) * dt_ns_) / static_cast<double>(dt_ns_);
  const std::size_t i = s + 1;  // segment [grid i, grid i+1] uses controls i-1 .. i+2
  const Basis B(u);
  const double inv_dt = 1e9 / static_cast<double>(dt_ns_);

  Quat q = q_[i - 1];
  Vec3 w = Vec3::Zero(), al = Vec3::Zero();  // per u and per u^2
  Vec3 p = p_[i - 1], v = Vec3::Zero(), a = Vec3::Zero();
  for (int jj = 1; jj <= 3; ++jj) {
    const std::size_t k = i - 1 + static_cast<std::size_t>(jj);
    const Vec3& d = dq_[k];
    const Quat A = quat_exp(B.b[jj] * d);
    const Mat3 At = A.toRotationMatrix().transpose();
    q = q * A;
    w = At * w + B.d1[jj] * d;
    al = At * al + B.d2[jj] * d + w.cross(B.d1[jj] * d);
    const Vec3 dp = p_[k] - p_[k - 1];
    p += B.b[jj] * dp;
    v += B.d1[jj] * dp;
    a += B.d2[jj] * dp;
  }
  Kinematics K;
  K.T_W_B = Pose(q, p);
  K.v_W = v * inv_dt;
  K.a_W = a * inv_dt * inv_dt;
  K.omega_B = w * inv_dt;
  K.alpha_B = al * inv_dt * inv_dt;
  return K;
}

std::unique_ptr<Trajectory> make_file_trajectory(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file))
    throw InputError(file.string() + ": trajectory file not found");
  const std::vector<StampedPose> poses = read_trajectory(file);
  return std::make_unique<SplineTrajectory>(poses, 0, file.string());
}

}  // namespace vifault::sim
