#include "feature_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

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

}  // namespace vifault::vio
