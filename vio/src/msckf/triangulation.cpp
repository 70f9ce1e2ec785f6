#include "triangulation.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace vifault::vio {

TriangulationOptions triangulation_options(const MsckfConfig& cfg) {
  TriangulationOptions o;
  o.iterations = cfg.triangulation_iterations;
  o.min_depth_m = cfg.min_depth_m;
  o.max_depth_m = cfg.max_depth_m;
  o.max_condition = cfg.max_triangulation_cond;
  return o;
}

TriangulationStatus triangulate(const std::vector<Clone>& clones, const Rig& rig,
                                const std::vector<WindowObservation>& obs,
                                const TriangulationOptions& opt, Vec3& p_W) {
  const double min_depth_m = opt.min_depth_m, max_depth_m = opt.max_depth_m;
  if (obs.size() < 2) return TriangulationStatus::kTooFewViews;
  // Camera poses T_C_W of every observation.
  const std::size_t n = obs.size();
  std::vector<Pose> T_C_W(n);
  for (std::size_t j = 0; j < n; ++j) {
    const Clone& c = clones[static_cast<std::size_t>(obs[j].clone)];
    const Pose T_W_C = Pose(c.q_W_B, c.p_W_B) * rig.cam[obs[j].cam].T_B_C;
    T_C_W[j] = T_W_C.inverse();
  }
  // Linear: minimize the squared distances to the bearing rays.
  Mat3 A = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (std::size_t j = 0; j < n; ++j) {
    const Mat3 R_W_C = T_C_W[j].q.conjugate().toRotationMatrix();
    const Vec3 c_W = -(R_W_C * T_C_W[j].p);
    const Vec3 f = (R_W_C * Vec3(obs[j].m.x(), obs[j].m.y(), 1.0)).normalized();
    const Mat3 Pj = Mat3::Identity() - f * f.transpose();
    A += Pj;
    b += Pj * c_W;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(A, Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues()(0), lmax = es.eigenvalues()(2);
  if (!(lmin > 0.0) || lmax / lmin > opt.max_condition) return TriangulationStatus::kIllConditioned;
  Vec3 p = A.ldlt().solve(b);
  if (!p.allFinite()) return TriangulationStatus::kIllConditioned;

  // Gauss-Newton on the inverse depth in the anchor camera (the first observation).
  const Pose& T_A_W = T_C_W[0];
  const Pose T_W_A = T_A_W.inverse();
  Vec3 p_A = T_A_W * p;
  if (!(p_A.z() > min_depth_m) || !(p_A.z() < max_depth_m)) return TriangulationStatus::kBadDepth;
  Vec3 x(p_A.x() / p_A.z(), p_A.y() / p_A.z(), 1.0 / p_A.z());
  std::vector<Mat3> R_j(n);
  std::vector<Vec3> t_j(n);
  for (std::size_t j = 0; j < n; ++j) {
    const Pose T = T_C_W[j] * T_W_A;
    R_j[j] = T.R();
    t_j[j] = T.p;
  }
  auto cost_of = [&](const Vec3& xx) {
    double c = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      const Vec3 q = R_j[j] * Vec3(xx.x(), xx.y(), 1.0) + xx.z() * t_j[j];
      if (!(q.z() > 0.0)) return opt.behind_camera_cost;
      c += (obs[j].m - q.head<2>() / q.z()).squaredNorm();
    }
    return c;
  };
  double cost = cost_of(x);
  double lambda = opt.initial_lambda;
  for (int it = 0; it < opt.iterations; ++it) {
    Mat3 H = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    for (std::size_t j = 0; j < n; ++j) {
      const Vec3 q = R_j[j] * Vec3(x.x(), x.y(), 1.0) + x.z() * t_j[j];
      const double iz = 1.0 / q.z();
      Mat23 Jh;
      Jh << iz, 0.0, -q.x() * iz * iz, 0.0, iz, -q.y() * iz * iz;
      Mat3 Jq;
      Jq.col(0) = R_j[j].col(0);
      Jq.col(1) = R_j[j].col(1);
      Jq.col(2) = t_j[j];
      const Mat23 J = Jh * Jq;
      const Vec2 e = obs[j].m - q.head<2>() * iz;
      H += J.transpose() * J;
      g += J.transpose() * e;
    }
    Mat3 Hd = H;
    Hd.diagonal() *= (1.0 + lambda);
    const Vec3 dx = Hd.ldlt().solve(g);
    if (!dx.allFinite()) break;
    const Vec3 xn = x + dx;
    const double cn = cost_of(xn);
    if (cn < cost) {
      x = xn;
      const bool small = dx.norm() < opt.relative_step_tolerance * (1.0 + x.norm()) ||
                         cost - cn < opt.cost_decrease_tolerance;
      cost = cn;
      lambda = std::max(opt.min_lambda, lambda * opt.lambda_decrease);
      if (small) break;
    } else {
      lambda *= opt.lambda_increase;
      if (lambda > opt.max_lambda) break;
    }
  }
  if (!(x.z() > 1.0 / max_depth_m) || !(x.z() < 1.0 / min_depth_m))
    return TriangulationStatus::kBadDepth;
  p_A = Vec3(x.x(), x.y(), 1.0) / x.z();
  p_W = T_W_A * p_A;
  for (std::size_t j = 0; j < n; ++j) {
    if (!((T_C_W[j] * p_W).z() > min_depth_m)) return TriangulationStatus::kBadDepth;
  }
  return p_W.allFinite() ? TriangulationStatus::kOk : TriangulationStatus::kIllConditioned;
}

}  // namespace vifault::vio
