// Cumulative cubic B-spline on SO(3) x R3 (Kim, Kim, Shin 1995; derivatives after Sommer et al.
// 2020, "Efficient derivative computation for cumulative B-splines on Lie groups"), fitted to
// recorded poses by penalized least squares (a cubic smoothing spline, e.g. Eilers & Marx 1996
// for the B-spline form).
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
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

/// Standard (non-cumulative) uniform cubic B-spline basis N_j(u) and its second derivative in u.
void std_basis(double u, double n[4], double d2[4]) {
  const double u2 = u * u, u3 = u2 * u, v = 1.0 - u;
  n[0] = v * v * v / 6.0;
  n[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
  n[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
  n[3] = u3 / 6.0;
  d2[0] = v, d2[1] = 3.0 * u - 2.0, d2[2] = 1.0 - 3.0 * u, d2[3] = u;
}

/// A uniform grid of cubic B-spline segments starting at t0: segment and local parameter of t.
struct Grid {
  TimeNs t0_ns = 0, dt_ns = 1;
  std::size_t n_seg = 1;
  void locate(TimeNs t_ns, std::size_t& s, double& u) const {
    const TimeNs rel = std::clamp<TimeNs>(t_ns - t0_ns, 0, static_cast<TimeNs>(n_seg) * dt_ns);
    s = std::min(static_cast<std::size_t>(rel / dt_ns), n_seg - 1);
    u = static_cast<double>(rel - static_cast<TimeNs>(s) * dt_ns) / static_cast<double>(dt_ns);
  }
};

/// Factorized normal matrix of a penalized least-squares B-spline fit on `g`:
/// sum_i |sum_j N_j(t_i) c_j - y_i|^2 + lambda * int |c''(t)|^2 dt (+ a tiny ridge on second
/// differences so that knots without samples stay determined).
class PenalizedFit {
 public:
  PenalizedFit(const Grid& g, const std::vector<StampedPose>& poses, double lambda) : g_(g) {
    const std::size_t nc = g.n_seg + 3;
    std::vector<Eigen::Triplet<double>> tr;
    tr.reserve(poses.size() * 16 + g.n_seg * 16 + nc * 9);
    double n[4], d2[4];
    for (const StampedPose& sp : poses) {
      std::size_t s;
      double u;
      g.locate(sp.t_ns, s, u);
      std_basis(u, n, d2);
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k)
          tr.emplace_back(static_cast<int>(s) + j, static_cast<int>(s) + k, n[j] * n[k]);
    }
    // int N_j'' N_k'' dt over a segment = (1 / dt^3) int_0^1 d2_j d2_k du (2-point Gauss, exact).
    const double dt_s = ns_to_s(g.dt_ns);
    double m[4][4] = {};
    for (double ug : {0.5 - 0.5 / std::sqrt(3.0), 0.5 + 0.5 / std::sqrt(3.0)}) {
      std_basis(ug, n, d2);
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) m[j][k] += 0.5 * d2[j] * d2[k];
    }
    const double w = lambda / (dt_s * dt_s * dt_s);
    if (w > 0.0)
      for (std::size_t s = 0; s < g.n_seg; ++s)
        for (int j = 0; j < 4; ++j)
          for (int k = 0; k < 4; ++k)
            tr.emplace_back(static_cast<int>(s) + j, static_cast<int>(s) + k, w * m[j][k]);
    const double ridge = 1e-9;
    for (std::size_t c = 1; c + 1 < nc; ++c) {
      const int i[3] = {static_cast<int>(c) - 1, static_cast<int>(c), static_cast<int>(c) + 1};
      const double d[3] = {1.0, -2.0, 1.0};
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) tr.emplace_back(i[j], i[k], ridge * d[j] * d[k]);
    }
    Eigen::SparseMatrix<double> A(static_cast<int>(nc), static_cast<int>(nc));
    A.setFromTriplets(tr.begin(), tr.end());
    llt_.compute(A);
    if (llt_.info() != Eigen::Success)
      throw RuntimeFailure("spline fit: the normal equations are singular");
  }
  /// Control values for per-control right-hand sides (B^T y - penalty gradient), n_c x 3.
  Eigen::MatrixX3d solve(const Eigen::MatrixX3d& rhs) const { return llt_.solve(rhs); }

 private:
  Grid g_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>>
      llt_;
};

/// Pose of the recording at time t (linear position, slerp rotation between samples).
Quat slerp_q(const Quat& a, const Quat& b, double alpha);
StampedPose sample_at(const std::vector<StampedPose>& poses, TimeNs t_ns) {
  t_ns = std::clamp(t_ns, poses.front().t_ns, poses.back().t_ns);
  auto it = std::upper_bound(poses.begin(), poses.end(), t_ns,
                             [](TimeNs t, const StampedPose& p) { return t < p.t_ns; });
  if (it == poses.end()) return poses.back();
  if (it == poses.begin()) return poses.front();
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double alpha = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return {t_ns, Pose(slerp_q(a.T.q, b.T.q, alpha), a.T.p + alpha * (b.T.p - a.T.p))};
}

Quat slerp_q(const Quat& a, const Quat& b, double alpha) {
  return (a * quat_exp(alpha * quat_log(a.conjugate() * b))).normalized();
}

}  // namespace

SplineTrajectory::SplineTrajectory(const std::vector<StampedPose>& poses,
                                   const SplineFitOptions& fit, std::string source)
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
  if (fit.method != "smooth" && fit.method != "interpolate")
    throw InputError(source_ + ": spline fit method '" + fit.method +
                     "' is not one of: interpolate, smooth");
  std::vector<TimeNs> d;
  for (std::size_t i = 1; i < poses.size(); ++i) d.push_back(poses[i].t_ns - poses[i - 1].t_ns);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const TimeNs median_dt_ns = d[d.size() / 2];
  t0_ns_ = poses.front().t_ns;
  const TimeNs span = poses.back().t_ns - t0_ns_;
  report_.method = fit.method;
  report_.samples = poses.size();
  report_.sample_rate_hz = static_cast<double>(poses.size() - 1) / ns_to_s(span);

  if (fit.method == "interpolate")
    interpolate(poses, median_dt_ns);
  else
    smooth(poses, fit, median_dt_ns);
  measure_fit(poses);
}

void SplineTrajectory::interpolate(const std::vector<StampedPose>& poses, TimeNs median_dt_ns) {
  const TimeNs span = poses.back().t_ns - t0_ns_;
  // Resample onto the uniform grid of the median spacing (linear position, slerp rotation),
  // then pad one control point at each end by extrapolation so the spline covers
  // [first, last] grid time.
  dtp_ns_ = dtq_ns_ = median_dt_ns;
  const std::size_t n = static_cast<std::size_t>(span / median_dt_ns) + 1;  // grid points
  if (n < 4) throw InputError(source_ + ": trajectory too short for a spline");
  q_.resize(n + 2);
  p_.resize(n + 2);
  std::size_t j = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs t = t0_ns_ + static_cast<TimeNs>(k) * median_dt_ns;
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
  t1_ns_ = t0_ns_ + static_cast<TimeNs>(n - 1) * median_dt_ns;
  report_.knot_spacing_position_s = report_.knot_spacing_rotation_s = ns_to_s(median_dt_ns);
}

void SplineTrajectory::smooth(const std::vector<StampedPose>& poses, const SplineFitOptions& fit,
                              TimeNs median_dt_ns) {
  if (!(fit.position_noise_m >= 0.0) || !(fit.rotation_noise_deg >= 0.0) ||
      !(fit.knot_spacing_s >= 0.0))
    throw InputError(source_ + ": spline fit noise levels and knot spacing must be >= 0");
  // A cubic smoothing spline, sum |r_i|^2 + lambda int |x''|^2 dt, filters the samples with
  // H(w) = 1 / (1 + (w / w_c)^4), w_c^4 = f / lambda (f: sample rate). White noise of std
  // sigma then leaves var(x'') = sigma^2 w_c^5 / (8 sqrt(2) f) and
  // var(x') = sigma^2 w_c^3 / (8 sqrt(2) f): w_c is the largest corner at which the noise
  // adds kFitAccelNoise to the acceleration and kFitGyroNoise to the angular rate.
  const double f = report_.sample_rate_hz;
  const double k8 = 8.0 * std::numbers::sqrt2 * f;
  const double sp = fit.position_noise_m;
  const double sr = fit.rotation_noise_deg * std::numbers::pi / 180.0;
  report_.position_noise_m = sp;
  report_.rotation_noise_deg = sr * 180.0 / std::numbers::pi;
  const double wp =
      sp > 0.0 ? std::pow(k8 * kFitAccelNoise * kFitAccelNoise / (sp * sp), 0.2) : 0.0;
  const double wr = sr > 0.0 ? std::cbrt(k8 * kFitGyroNoise * kFitGyroNoise / (sr * sr)) : 0.0;
  const double lp = wp > 0.0 ? f / std::pow(wp, 4) : 0.0;
  const double lr = wr > 0.0 ? f / std::pow(wr, 4) : 0.0;
  // Knots a quarter period of the corner apart (the spline space then holds the smoothing
  // spline's passband), never closer than the samples.
  auto knot = [&](double w) {
    TimeNs k = median_dt_ns;
    if (fit.knot_spacing_s > 0.0)
      k = std::max<TimeNs>(s_to_ns(fit.knot_spacing_s), 1000);
    else if (w > 0.0)
      k = std::max(k, (s_to_ns(std::numbers::pi / (4.0 * w)) / 1000) * 1000);
    return k;
  };
  dtp_ns_ = knot(wp);
  dtq_ns_ = knot(wr);
  t1_ns_ = poses.back().t_ns;
  report_.knot_spacing_position_s = ns_to_s(dtp_ns_);
  report_.knot_spacing_rotation_s = ns_to_s(dtq_ns_);
  report_.cutoff_position_hz = wp / (2.0 * std::numbers::pi);
  report_.cutoff_rotation_hz = wr / (2.0 * std::numbers::pi);
  fit_position(poses, lp);
  report_.rotation_iterations = fit_rotation(poses, lr);
}

void SplineTrajectory::measure_fit(const std::vector<StampedPose>& poses) {
  double sp2 = 0, sr2 = 0;
  for (const StampedPose& sp : poses) {
    const Kinematics k = at(sp.t_ns);
    const double ep = (k.T_W_B.p - sp.T.p).norm();
    const double er = rotation_angle(k.T_W_B.q, sp.T.q) * 180.0 / std::numbers::pi;
    sp2 += ep * ep;
    sr2 += er * er;
    report_.max_position_m = std::max(report_.max_position_m, ep);
    report_.max_rotation_deg = std::max(report_.max_rotation_deg, er);
  }
  report_.rms_position_m = std::sqrt(sp2 / static_cast<double>(poses.size()));
  report_.rms_rotation_deg = std::sqrt(sr2 / static_cast<double>(poses.size()));
}

void SplineTrajectory::fit_position(const std::vector<StampedPose>& poses, double lambda) {
  Grid g{t0_ns_, dtp_ns_, static_cast<std::size_t>((t1_ns_ - t0_ns_ + dtp_ns_ - 1) / dtp_ns_)};
  g.n_seg = std::max<std::size_t>(g.n_seg, 1);
  const PenalizedFit solver(g, poses, lambda);
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(static_cast<int>(g.n_seg + 3), 3);
  double n[4], d2[4];
  for (const StampedPose& sp : poses) {
    std::size_t s;
    double u;
    g.locate(sp.t_ns, s, u);
    std_basis(u, n, d2);
    for (int j = 0; j < 4; ++j) rhs.row(static_cast<int>(s) + j) += n[j] * sp.T.p.transpose();
  }
  const Eigen::MatrixX3d c = solver.solve(rhs);
  p_.resize(g.n_seg + 3);
  for (std::size_t k = 0; k < p_.size(); ++k) p_[k] = c.row(static_cast<int>(k)).transpose();
}

int SplineTrajectory::fit_rotation(const std::vector<StampedPose>& poses, double lambda) {
  // Gauss-Newton on SO(3): control k moves by R_k <- R_k Exp(delta_k), and the curve moves to
  // first order by R(t) Exp(sum_k N_k(t) delta_k) (exact when the controls are close to each
  // other, as with knots much closer than a turn). Each step is a linear penalized fit of the
  // residuals Log(R(t_i)^-1 R_i), with the same normal matrix; the penalty acts on the angular
  // acceleration alpha_B(t) + delta''(t).
  Grid g{t0_ns_, dtq_ns_, static_cast<std::size_t>((t1_ns_ - t0_ns_ + dtq_ns_ - 1) / dtq_ns_)};
  g.n_seg = std::max<std::size_t>(g.n_seg, 1);
  const std::size_t nc = g.n_seg + 3;
  const PenalizedFit solver(g, poses, lambda);
  q_.resize(nc);
  for (std::size_t k = 0; k < nc; ++k)
    q_[k] = sample_at(poses, t0_ns_ + (static_cast<TimeNs>(k) - 1) * dtq_ns_).T.q;
  dq_.assign(nc, Vec3::Zero());
  auto update_dq = [&] {
    for (std::size_t k = 1; k < nc; ++k) dq_[k] = quat_log(q_[k - 1].conjugate() * q_[k]);
  };
  update_dq();
  const double dt_s = ns_to_s(dtq_ns_);
  // 3-point Gauss-Legendre on [0, 1] for int alpha . N_k'' dt.
  const double gu[3] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
  const double gw[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
  constexpr int kMaxIterations = 50;
  int it = 0;
  double n[4], d2[4];
  while (it < kMaxIterations) {
    ++it;
    Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(static_cast<int>(nc), 3);
    for (const StampedPose& sp : poses) {
      std::size_t s;
      double u;
      g.locate(sp.t_ns, s, u);
      std_basis(u, n, d2);
      Kinematics K;
      rotation_at(sp.t_ns, K);
      const Vec3 r = quat_log(K.T_W_B.q.conjugate() * sp.T.q);
      for (int j = 0; j < 4; ++j) rhs.row(static_cast<int>(s) + j) += n[j] * r.transpose();
    }
    if (lambda > 0.0) {
      for (std::size_t s = 0; s < g.n_seg; ++s) {
        for (int q = 0; q < 3; ++q) {
          const TimeNs t = t0_ns_ + static_cast<TimeNs>(s) * dtq_ns_ +
                           static_cast<TimeNs>(std::llround(gu[q] * static_cast<double>(dtq_ns_)));
          Kinematics K;
          rotation_at(t, K);
          std_basis(gu[q], n, d2);
          // int alpha . N_j'' dt over the segment = sum_q w_q alpha(u_q) d2_j(u_q) / dt.
          for (int j = 0; j < 4; ++j)
            rhs.row(static_cast<int>(s) + j) -=
                lambda * gw[q] * d2[j] / dt_s * K.alpha_B.transpose();
        }
      }
    }
    const Eigen::MatrixX3d delta = solver.solve(rhs);
    double max_step = 0.0;
    for (std::size_t k = 0; k < nc; ++k) {
      const Vec3 dk = delta.row(static_cast<int>(k)).transpose();
      q_[k] = (q_[k] * quat_exp(dk)).normalized();
      max_step = std::max(max_step, dk.norm());
    }
    update_dq();
    if (max_step < 1e-10) break;
  }
  return it;
}

void SplineTrajectory::rotation_at(TimeNs t_ns, Kinematics& K) const {
  const Grid g{t0_ns_, dtq_ns_, q_.size() - 3};
  std::size_t s;
  double u;
  g.locate(t_ns, s, u);
  const std::size_t i = s + 1;  // segment [grid i, grid i+1] uses controls i-1 .. i+2
  const Basis B(u);
  const double inv_dt = 1e9 / static_cast<double>(dtq_ns_);
  Quat q = q_[i - 1];
  Vec3 w = Vec3::Zero(), al = Vec3::Zero();  // per u and per u^2
  for (int jj = 1; jj <= 3; ++jj) {
    const Vec3& d = dq_[i - 1 + static_cast<std::size_t>(jj)];
    const Quat A = quat_exp(B.b[jj] * d);
    const Mat3 At = A.toRotationMatrix().transpose();
    q = q * A;
    w = At * w + B.d1[jj] * d;
    al = At * al + B.d2[jj] * d + w.cross(B.d1[jj] * d);
  }
  K.T_W_B.q = q;
  K.omega_B = w * inv_dt;
  K.alpha_B = al * inv_dt * inv_dt;
}

void SplineTrajectory::position_at(TimeNs t_ns, Kinematics& K) const {
  const Grid g{t0_ns_, dtp_ns_, p_.size() - 3};
  std::size_t s;
  double u;
  g.locate(t_ns, s, u);
  const std::size_t i = s + 1;
  const Basis B(u);
  const double inv_dt = 1e9 / static_cast<double>(dtp_ns_);
  Vec3 p = p_[i - 1], v = Vec3::Zero(), a = Vec3::Zero();
  for (int jj = 1; jj <= 3; ++jj) {
    const std::size_t k = i - 1 + static_cast<std::size_t>(jj);
    const Vec3 dp = p_[k] - p_[k - 1];
    p += B.b[jj] * dp;
    v += B.d1[jj] * dp;
    a += B.d2[jj] * dp;
  }
  K.T_W_B.p = p;
  K.v_W = v * inv_dt;
  K.a_W = a * inv_dt * inv_dt;
}

Kinematics SplineTrajectory::at(TimeNs t_ns) const {
  Kinematics K;
  rotation_at(t_ns, K);
  position_at(t_ns, K);
  return K;
}

std::unique_ptr<Trajectory> make_file_trajectory(const std::filesystem::path& file,
                                                 const SplineFitOptions& fit) {
  if (!std::filesystem::is_regular_file(file))
    throw InputError(file.string() + ": trajectory file not found");
  const std::vector<StampedPose> poses = read_trajectory(file);
  // read_trajectory keeps NaN / Inf poses (a diverged estimate is scored, not refused); a
  // trajectory to simulate along needs finite ones, or the sequence would hold NaN.
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!poses[i].T.p.allFinite() || !poses[i].T.q.coeffs().allFinite())
      throw InputError(file.string() + ": pose " + std::to_string(i + 1) + " (t " +
                       format_seconds(poses[i].t_ns) +
                       " s) is not finite; a trajectory to simulate needs finite poses");
  // Positions far beyond any room: the IMU samples derived from them would overflow.
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!(poses[i].T.p.lpNorm<Eigen::Infinity>() <= 1e6))
      throw InputError(file.string() + ": pose " + std::to_string(i + 1) + " (t " +
                       format_seconds(poses[i].t_ns) + " s) lies beyond 1e6 m");
  return std::make_unique<SplineTrajectory>(poses, fit, file.string());
}

}  // namespace vifault::sim
