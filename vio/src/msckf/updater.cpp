#include "vifault/vio/updater.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

namespace vifault::vio {

Rig::Rig(const CameraCalib& c0, const CameraCalib& c1) {
  cam[0] = c0;
  cam[1] = c1;
  T_C_B[0] = c0.T_B_C.inverse();
  T_C_B[1] = c1.T_B_C.inverse();
}

namespace {

/// Position of every observation's clone in the sorted `clone_ids`.
std::vector<int> compact_clone_index(const std::vector<WindowObservation>& obs,
                                     const std::vector<int>& clone_ids) {
  std::vector<int> kj(obs.size());
  for (std::size_t j = 0; j < obs.size(); ++j)
    kj[j] = static_cast<int>(
        std::lower_bound(clone_ids.begin(), clone_ids.end(), obs[j].clone) - clone_ids.begin());
  return kj;
}

}  // namespace

TriangulationStatus triangulate(const std::vector<Clone>& clones, const Rig& rig,
                                const std::vector<WindowObservation>& obs, int iterations,
                                double min_depth_m, double max_depth_m, double max_cond,
                                Vec3& p_W) {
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
  if (!(lmin > 0.0) || lmax / lmin > max_cond) return TriangulationStatus::kIllConditioned;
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
      if (!(q.z() > 0.0)) return 1e30;
      c += (obs[j].m - q.head<2>() / q.z()).squaredNorm();
    }
    return c;
  };
  double cost = cost_of(x);
  double lambda = 1e-6;
  for (int it = 0; it < iterations; ++it) {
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
      const bool small = dx.norm() < 1e-10 * (1.0 + x.norm()) || cost - cn < 1e-14;
      cost = cn;
      lambda = std::max(1e-9, lambda * 0.1);
      if (small) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;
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

bool observation_jacobian(const Clone& c, const Rig& rig, int cam, const Vec2& uv,
                          const Vec3& p_W, const Vec3& p_lin, bool fej,
                          Eigen::Matrix<double, 2, 6>& H_c, Eigen::Matrix<double, 2, 3>& H_f,
                          Vec2& r) {
  const Pose& T_C_B = rig.T_C_B[cam];
  const CameraModel& model = rig.cam[cam].model;
  Vec2 uv_hat;
  if (!model.project(T_C_B * (c.q_W_B.conjugate() * (p_W - c.p_W_B)), uv_hat)) return false;
  const Quat& q = fej ? c.q_fej : c.q_W_B;
  const Vec3& p = fej ? c.p_fej : c.p_W_B;
  const Mat3 R_B_W = q.conjugate().toRotationMatrix();
  Vec2 uv_l;
  Mat23 Jp;
  if (!model.project(T_C_B * (R_B_W * (p_lin - p)), uv_l, &Jp)) return false;
  const Eigen::Matrix<double, 2, 3> JR = Jp * (T_C_B.R() * R_B_W);
  H_c.leftCols<3>() = JR * skew(p_lin - p);
  H_c.rightCols<3>() = -JR;
  H_f = JR;
  r = uv - uv_hat;
  return true;
}

bool feature_jacobian(const std::vector<Clone>& clones, const Rig& rig,
                      const std::vector<WindowObservation>& obs, const Vec3& p_W, bool fej,
                      std::vector<int>& clone_ids, Eigen::MatrixXd& H_x, Eigen::MatrixXd& H_f,
                      Eigen::VectorXd& r) {
  clone_ids.clear();
  for (const auto& o : obs) clone_ids.push_back(o.clone);
  std::sort(clone_ids.begin(), clone_ids.end());
  clone_ids.erase(std::unique(clone_ids.begin(), clone_ids.end()), clone_ids.end());
  const int m = 2 * static_cast<int>(obs.size());
  H_x.setZero(m, kCloneDim * static_cast<int>(clone_ids.size()));
  H_f.resize(m, 3);
  r.resize(m);
  const std::vector<int> kj = compact_clone_index(obs, clone_ids);
  Eigen::Matrix<double, 2, 6> Hc;
  Eigen::Matrix<double, 2, 3> Hf;
  Vec2 rj;
  for (std::size_t j = 0; j < obs.size(); ++j) {
    const WindowObservation& o = obs[j];
    if (!observation_jacobian(clones[static_cast<std::size_t>(o.clone)], rig, o.cam, o.uv, p_W,
                              p_W, fej, Hc, Hf, rj))
      return false;
    const int row = 2 * static_cast<int>(j);
    H_x.block<2, 6>(row, kCloneDim * kj[j]) = Hc;
    H_f.block<2, 3>(row, 0) = Hf;
    r.segment<2>(row) = rj;
  }
  return r.allFinite() && H_x.allFinite();
}

void nullspace_project(Eigen::MatrixXd& H_f, Eigen::MatrixXd& H_x, Eigen::VectorXd& r,
                       RangeRows* top) {
  // Givens rotations zero H_f below its diagonal, bottom up; the same rotations applied to
  // [H_x r]. Rows 3.. of the result are orthogonal to the range of H_f.
  const Eigen::Index m = H_f.rows(), nx = H_x.cols();
  for (Eigen::Index j = 0; j < H_f.cols(); ++j) {
    for (Eigen::Index i = m - 1; i > j; --i) {
      const double a = H_f(i - 1, j), b = H_f(i, j);
      if (b == 0.0) continue;
      const double h = std::hypot(a, b), c = a / h, s = b / h;
      for (Eigen::Index k = j; k < H_f.cols(); ++k) {
        const double u = H_f(i - 1, k), v = H_f(i, k);
        H_f(i - 1, k) = c * u + s * v;
        H_f(i, k) = -s * u + c * v;
      }
      for (Eigen::Index k = 0; k < nx; ++k) {
        const double u = H_x(i - 1, k), v = H_x(i, k);
        H_x(i - 1, k) = c * u + s * v;
        H_x(i, k) = -s * u + c * v;
      }
      const double u = r(i - 1), v = r(i);
      r(i - 1) = c * u + s * v;
      r(i) = -s * u + c * v;
    }
  }
  if (top) {
    top->H_x = H_x.topRows(3);
    top->R = H_f.topRows<3>().triangularView<Eigen::Upper>();
    top->r = r.head<3>();
  }
  H_x = H_x.bottomRows(m - 3).eval();
  r = r.tail(m - 3).eval();
}

double chi2_95(int dof) {
  static constexpr double kTable[31] = {
      0.0,    3.841,  5.991,  7.815,  9.488,  11.070, 12.592, 14.067, 15.507, 16.919, 18.307,
      19.675, 21.026, 22.362, 23.685, 24.996, 26.296, 27.587, 28.869, 30.144, 31.410, 32.671,
      33.924, 35.172, 36.415, 37.652, 38.885, 40.113, 41.337, 42.557, 43.773};
  if (dof <= 0) return 0.0;
  if (dof <= 30) return kTable[dof];
  const double k = dof, z = 1.6448536269514722;
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

double mahalanobis(const Eigen::MatrixXd& P, const std::vector<int>& clone_ids,
                   const Eigen::MatrixXd& H_x, const Eigen::VectorXd& r, double sigma2,
                   int n_landmarks) {
  const int k = static_cast<int>(clone_ids.size());
  Eigen::MatrixXd Ps(kCloneDim * k, kCloneDim * k);
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b)
      Ps.block<kCloneDim, kCloneDim>(kCloneDim * a, kCloneDim * b) =
          P.block<kCloneDim, kCloneDim>(FilterState::clone_offset(clone_ids[a], n_landmarks),
                                        FilterState::clone_offset(clone_ids[b], n_landmarks));
  // P is stored full and symmetric: two general products are faster than a selfadjoint one.
  const Eigen::MatrixXd T = H_x * Ps;
  Eigen::MatrixXd S(H_x.rows(), H_x.rows());
  S.noalias() = T * H_x.transpose();
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return r.dot(llt.solve(r));
}

double feature_chi2(const Eigen::MatrixXd& P, const std::vector<WindowObservation>& obs,
                    const std::vector<int>& clone_ids, const Eigen::MatrixXd& H_x,
                    const Eigen::MatrixXd& H_f, const Eigen::VectorXd& r, double sigma2,
                    int n_landmarks) {
  const int n = static_cast<int>(obs.size()), m = 2 * n, k = static_cast<int>(clone_ids.size());
  if (n < 2 || H_x.rows() != m || H_f.rows() != m || r.size() != m)
    return std::numeric_limits<double>::infinity();
  const std::vector<int> kj = compact_clone_index(obs, clone_ids);
  std::vector<int> off(static_cast<std::size_t>(k));
  for (int a = 0; a < k; ++a)
    off[static_cast<std::size_t>(a)] = FilterState::clone_offset(clone_ids[static_cast<std::size_t>(a)], n_landmarks);
  // T = H_x P_cc (rows of observation j only touch its clone's 6 columns of H_x).
  Eigen::MatrixXd T(m, kCloneDim * k);
  for (int j = 0; j < n; ++j) {
    const int cj = kj[static_cast<std::size_t>(j)];
    const Eigen::Matrix<double, 2, 6> Hj = H_x.block<2, 6>(2 * j, kCloneDim * cj);
    for (int a = 0; a < k; ++a)
      T.block<2, 6>(2 * j, kCloneDim * a).noalias() =
          Hj * P.block<6, 6>(off[static_cast<std::size_t>(cj)], off[static_cast<std::size_t>(a)]);
  }
  // S = T H_x^T + sigma2 I, lower triangle (LLT reads only that).
  Eigen::MatrixXd S(m, m);
  for (int j = 0; j < n; ++j)
    for (int l = 0; l <= j; ++l) {
      const int cl = kj[static_cast<std::size_t>(l)];
      S.block<2, 2>(2 * j, 2 * l).noalias() =
          T.block<2, 6>(2 * j, kCloneDim * cl) * H_x.block<2, 6>(2 * l, kCloneDim * cl).transpose();
    }
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  Eigen::MatrixXd B(m, 4);
  B.leftCols<3>() = H_f;
  B.col(3) = r;
  const Eigen::MatrixXd Y = llt.solve(B);  // S^-1 [H_f r]
  const Eigen::Matrix3d G = H_f.transpose() * Y.leftCols<3>();
  const Eigen::Vector3d u = H_f.transpose() * Y.col(3);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(G);
  if (ldlt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const double chi2 = r.dot(Y.col(3)) - u.dot(ldlt.solve(u));
  return std::isfinite(chi2) ? std::max(chi2, 0.0) : std::numeric_limits<double>::infinity();
}

bool projected_information(const std::vector<WindowObservation>& obs,
                           const std::vector<int>& clone_ids, const Eigen::MatrixXd& H_x,
                           const Eigen::MatrixXd& H_f, const Eigen::VectorXd& r,
                           Eigen::MatrixXd& J_f, Eigen::VectorXd& b_f) {
  const int n = static_cast<int>(obs.size()), k = static_cast<int>(clone_ids.size());
  if (H_x.rows() != 2 * n || H_f.rows() != 2 * n || r.size() != 2 * n) return false;
  J_f.setZero(kCloneDim * k, kCloneDim * k);
  b_f.setZero(kCloneDim * k);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(kCloneDim * k, 3);  // H_x^T H_f
  const std::vector<int> kj = compact_clone_index(obs, clone_ids);
  for (int j = 0; j < n; ++j) {
    const int cj = kj[static_cast<std::size_t>(j)];
    const Eigen::Matrix<double, 2, 6> Hj = H_x.block<2, 6>(2 * j, kCloneDim * cj);
    J_f.block<6, 6>(kCloneDim * cj, kCloneDim * cj).noalias() += Hj.transpose() * Hj;
    W.middleRows<6>(kCloneDim * cj).noalias() += Hj.transpose() * H_f.middleRows<2>(2 * j);
    b_f.segment<6>(kCloneDim * cj).noalias() += Hj.transpose() * r.segment<2>(2 * j);
  }
  const Eigen::Matrix3d G = H_f.transpose() * H_f;
  const Eigen::LLT<Eigen::Matrix3d> llt(G);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::MatrixXd WG = llt.solve(W.transpose()).transpose();  // W G^-1
  J_f.noalias() -= WG * W.transpose();
  b_f.noalias() -= WG * (H_f.transpose() * r);
  return J_f.allFinite() && b_f.allFinite();
}

bool insert_landmark(
    Eigen::MatrixXd& P, const std::vector<int>& cols, const RangeRows& top, double sigma2,
    Eigen::Index o, const Eigen::VectorXd& dx_c, Eigen::Vector3d& df,
    const std::function<bool(const Eigen::Vector3d&, const Eigen::Matrix3d&)>& accept) {
  const Eigen::Index n = P.rows(), c = static_cast<Eigen::Index>(cols.size());
  if (top.H_x.rows() != 3 || top.H_x.cols() != c || dx_c.size() != c || o < 0 || o > n)
    return false;
  const Eigen::Matrix3d Rinv = top.R.triangularView<Eigen::Upper>().solve(Eigen::Matrix3d::Identity());
  const Eigen::MatrixXd A = Rinv * top.H_x;  // 3 x c
  Eigen::MatrixXd P_rows(c, n);
  for (Eigen::Index k = 0; k < c; ++k) P_rows.row(k) = P.row(cols[static_cast<std::size_t>(k)]);
  Eigen::MatrixXd P_cc(c, c);
  for (Eigen::Index k = 0; k < c; ++k) P_cc.col(k) = P_rows.col(cols[static_cast<std::size_t>(k)]);
  const Eigen::MatrixXd P_fx = -A * P_rows;  // 3 x n
  Eigen::Matrix3d P_ff = A * P_cc * A.transpose() + sigma2 * Rinv * Rinv.transpose();
  P_ff = (0.5 * (P_ff + P_ff.transpose())).eval();
  df = Rinv * (top.r - top.H_x * dx_c);
  if (!P_fx.allFinite() || !P_ff.allFinite() || !df.allFinite()) return false;
  if (accept && !accept(df, P_ff)) return false;
  const Eigen::Index t = n - o;
  Eigen::MatrixXd Q(n + 3, n + 3);
  Q.topLeftCorner(o, o) = P.topLeftCorner(o, o);
  Q.topRightCorner(o, t) = P.topRightCorner(o, t);
  Q.bottomLeftCorner(t, o) = P.bottomLeftCorner(t, o);
  Q.bottomRightCorner(t, t) = P.bottomRightCorner(t, t);
  Q.block(o, 0, 3, o) = P_fx.leftCols(o);
  Q.block(o, o + 3, 3, t) = P_fx.rightCols(t);
  Q.block(0, o, o, 3) = P_fx.leftCols(o).transpose();
  Q.block(o + 3, o, t, 3) = P_fx.rightCols(t).transpose();
  Q.block<3, 3>(o, o) = P_ff;
  P.swap(Q);
  return true;
}

Eigen::VectorXd ekf_update(Eigen::MatrixXd& P, Eigen::MatrixXd H, Eigen::VectorXd r,
                           double sigma2) {
  const Eigen::Index n = P.rows();
  if (H.rows() > n) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(H);
    const Eigen::VectorXd qtr = qr.householderQ().transpose() * r;
    H = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>();
    r = qtr.head(n);
  }
  const Eigen::MatrixXd PHt = P * H.transpose();
  Eigen::MatrixXd S = H * PHt;
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) return Eigen::VectorXd::Zero(n);
  const Eigen::MatrixXd Kt = llt.solve(PHt.transpose());  // S^-1 H P
  P.noalias() -= PHt * Kt;
  return Kt.transpose() * r;
}

Eigen::VectorXd ekf_update_information(Eigen::MatrixXd& P, const Eigen::MatrixXd& J,
                                       const Eigen::VectorXd& b) {
  const int n = static_cast<int>(P.rows()), nc = static_cast<int>(J.rows());
  std::vector<int> cols(static_cast<std::size_t>(nc));
  for (int k = 0; k < nc; ++k) cols[static_cast<std::size_t>(k)] = n - nc + k;
  UpdateWorkspace ws;
  ekf_update_information(P, cols, J, b, ws);
  return ws.dx;
}

bool ekf_update_information(Eigen::MatrixXd& P, const std::vector<int>& cols,
                            const Eigen::MatrixXd& J, const Eigen::VectorXd& b,
                            UpdateWorkspace& ws) {
  // X = (I + J P_cc)^-1 [J P_c: | b]; I + J P_cc has eigenvalues >= 1 (J, P_cc PSD).
  const Eigen::Index n = P.rows(), c = static_cast<Eigen::Index>(cols.size());
  ws.dx.setZero(n);
  if (c == 0 || J.rows() != c || J.cols() != c || b.size() != c) return false;
  ws.P_c.resize(n, c);
  for (Eigen::Index k = 0; k < c; ++k) ws.P_c.col(k) = P.col(cols[static_cast<std::size_t>(k)]);
  ws.R.resize(c, n + 1);
  ws.R.leftCols(n).noalias() = J * ws.P_c.transpose();
  ws.R.col(n) = b;
  ws.M.resize(c, c);
  for (Eigen::Index k = 0; k < c; ++k) ws.M.col(k) = ws.R.col(cols[static_cast<std::size_t>(k)]);
  ws.M.diagonal().array() += 1.0;
  ws.lu.compute(ws.M);
  ws.X = ws.lu.solve(ws.R);
  if (!ws.X.allFinite()) return false;
  ws.dx.noalias() = ws.P_c * ws.X.col(n);
  // P -= P_:c X (symmetric: P_:c (I + J P_cc)^-1 J P_c:), lower triangle, then mirrored.
  P.triangularView<Eigen::Lower>() -= ws.P_c * ws.X.leftCols(n);
  for (Eigen::Index j = 1; j < n; ++j)
    for (Eigen::Index i = 0; i < j; ++i) P(i, j) = P(j, i);
  return true;
}

}  // namespace vifault::vio
