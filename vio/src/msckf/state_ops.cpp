#include "state_ops.hpp"

#include <cmath>

namespace vifault::vio {

namespace {

/// Removes rows and columns [o, o + k) of a square matrix.
void remove_block(Eigen::MatrixXd& P, Eigen::Index o, Eigen::Index k) {
  const Eigen::Index n = P.rows(), t = n - o - k;
  Eigen::MatrixXd Q(n - k, n - k);
  Q.topLeftCorner(o, o) = P.topLeftCorner(o, o);
  Q.topRightCorner(o, t) = P.topRightCorner(o, t);
  Q.bottomLeftCorner(t, o) = P.bottomLeftCorner(t, o);
  Q.bottomRightCorner(t, t) = P.bottomRightCorner(t, t);
  P.swap(Q);
}

/// The retraction of a pose: R <- Exp(dtheta) R (world-frame rotation error), p <- p + dp.
void retract_pose(Quat& q_W_B, Vec3& p_W_B, const Vec3& dtheta, const Vec3& dp) {
  q_W_B = (quat_exp(dtheta) * q_W_B).normalized();
  p_W_B += dp;
}

}  // namespace

void reset_state(FilterState& s, const ImuState& x0, const Mat15& P0) {
  const double td = s.td_s;
  const double var_td = s.P.rows() >= kImuDim ? s.P(kTimeOffsetIndex, kTimeOffsetIndex) : 0.0;
  s = FilterState();
  s.imu = x0;
  s.imu.q_W_B.normalize();
  s.q_fej = s.imu.q_W_B;
  s.p_fej = s.imu.p_W_B;
  s.v_fej = s.imu.v_W_B;
  s.P = Eigen::MatrixXd::Zero(kImuDim, kImuDim);
  s.P.topLeftCorner<kNavDim, kNavDim>() = P0;
  set_time_offset(s, td, var_td);
}

void set_time_offset(FilterState& s, double td_s, double var) {
  s.td_s = td_s;
  s.P.row(kTimeOffsetIndex).setZero();
  s.P.col(kTimeOffsetIndex).setZero();
  s.P(kTimeOffsetIndex, kTimeOffsetIndex) = var;
}

void propagate_covariance(FilterState& s, const Mat15& Phi_tot, const Mat15& Q_tot) {
  Eigen::MatrixXd& P = s.P;
  const Eigen::Index n = P.rows(), nc = n - kNavDim;
  P.topLeftCorner<kNavDim, kNavDim>() =
      Phi_tot * P.topLeftCorner<kNavDim, kNavDim>() * Phi_tot.transpose() + Q_tot;
  if (nc > 0) {
    P.topRightCorner(kNavDim, nc) = (Phi_tot * P.topRightCorner(kNavDim, nc)).eval();
    P.bottomLeftCorner(nc, kNavDim) = P.topRightCorner(kNavDim, nc).transpose();
  }
}

void inflate_bias(FilterState& s, double var_bg, double var_ba, double var_theta) {
  if (var_theta > 0.0 && std::isfinite(var_theta))
    s.P.diagonal().segment<3>(kErrTheta).array() += var_theta;
  if (var_bg > 0.0 && std::isfinite(var_bg))
    s.P.diagonal().segment<3>(kErrBg).array() += var_bg;
  if (var_ba > 0.0 && std::isfinite(var_ba))
    s.P.diagonal().segment<3>(kErrBa).array() += var_ba;
}

void augment_clone(FilterState& s, TimeNs t_frame_ns, const Eigen::Matrix<double, 6, 1>& J_td) {
  Clone c;
  c.t_ns = t_frame_ns;
  c.q_W_B = c.q_fej = s.imu.q_W_B;
  c.p_W_B = c.p_fej = s.imu.p_W_B;
  Eigen::MatrixXd& P = s.P;
  const Eigen::Index n = P.rows();
  Eigen::MatrixXd Q(n + kCloneDim, n + kCloneDim);
  Q.topLeftCorner(n, n) = P;
  // Rows of the clone: [I_6 0 ... J_td ...] times the state's error.
  Eigen::MatrixXd rows = P.topRows(kCloneDim);
  const bool coupled = !J_td.isZero(0.0);
  if (coupled) rows.noalias() += J_td * P.row(kTimeOffsetIndex);
  Q.bottomLeftCorner(kCloneDim, n) = rows;
  Q.topRightCorner(n, kCloneDim) = rows.transpose();
  Eigen::Matrix<double, 6, 6> Pcc = rows.leftCols<kCloneDim>();
  if (coupled) Pcc.noalias() += rows.col(kTimeOffsetIndex) * J_td.transpose();
  Q.bottomRightCorner<kCloneDim, kCloneDim>() = 0.5 * (Pcc + Pcc.transpose());
  P.swap(Q);
  s.clones.push_back(c);
}

void marginalize_clone(FilterState& s, int i) {
  remove_block(s.P, s.clone_offset(i), kCloneDim);
  s.clones.erase(s.clones.begin() + i);
}

bool insert_landmark(Eigen::MatrixXd& P, const std::vector<int>& cols, const RangeRows& top,
                     double sigma2, Eigen::Index o, const Eigen::VectorXd& dx_c,
                     Eigen::Vector3d& df, const LandmarkAcceptFn& accept) {
  const Eigen::Index n = P.rows(), c = static_cast<Eigen::Index>(cols.size());
  if (top.H_x.rows() != 3 || top.H_x.cols() != c || dx_c.size() != c || o < 0 || o > n)
    return false;
  const Eigen::Matrix3d Rinv =
      top.R.triangularView<Eigen::Upper>().solve(Eigen::Matrix3d::Identity());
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

bool add_landmark(FilterState& s, std::uint64_t id, const Vec3& p_W,
                  const std::vector<int>& clone_ids, const RangeRows& top, double sigma2,
                  const Eigen::VectorXd& dx_c, const LandmarkAcceptFn& accept) {
  std::vector<int> cols;
  for (int i : clone_ids)
    for (int k = 0; k < kCloneDim; ++k) cols.push_back(s.clone_offset(i) + k);
  Eigen::Vector3d df;
  if (!insert_landmark(s.P, cols, top, sigma2, FilterState::landmark_offset(s.n_landmarks()), dx_c,
                       df, accept))
    return false;
  Landmark l;
  l.id = id;
  l.p_W = l.p_fej = p_W + df;
  s.landmarks.push_back(l);
  return true;
}

void remove_landmark(FilterState& s, int j) {
  remove_block(s.P, FilterState::landmark_offset(j), kLandmarkDim);
  s.landmarks.erase(s.landmarks.begin() + j);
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

bool update_information(FilterState& s, const std::vector<int>& cols, const Eigen::MatrixXd& J,
                        const Eigen::VectorXd& b, UpdateWorkspace& ws) {
  if (!ekf_update_information(s.P, cols, J, b, ws)) return false;
  apply_correction(s, ws.dx);
  return true;
}

void apply_correction(FilterState& s, const Eigen::VectorXd& dx) {
  s.imu = imu_boxplus(s.imu, dx.head<kNavDim>());
  s.td_s += dx(kTimeOffsetIndex);
  for (int j = 0; j < s.n_landmarks(); ++j)
    s.landmarks[static_cast<std::size_t>(j)].p_W += dx.segment<3>(FilterState::landmark_offset(j));
  for (std::size_t i = 0; i < s.clones.size(); ++i) {
    const int o = s.clone_offset(static_cast<int>(i));
    Clone& c = s.clones[i];
    retract_pose(c.q_W_B, c.p_W_B, dx.segment<3>(o), dx.segment<3>(o + 3));
  }
}

ImuState imu_boxplus(const ImuState& x, const Vec15& dx) {
  ImuState y = x;
  retract_pose(y.q_W_B, y.p_W_B, dx.segment<3>(kErrTheta), dx.segment<3>(kErrPos));
  y.v_W_B += dx.segment<3>(kErrVel);
  y.bg += dx.segment<3>(kErrBg);
  y.ba += dx.segment<3>(kErrBa);
  return y;
}

Vec15 imu_boxminus(const ImuState& y, const ImuState& x) {
  Vec15 d;
  d.segment<3>(kErrTheta) = quat_log(y.q_W_B * x.q_W_B.conjugate());
  d.segment<3>(kErrPos) = y.p_W_B - x.p_W_B;
  d.segment<3>(kErrVel) = y.v_W_B - x.v_W_B;
  d.segment<3>(kErrBg) = y.bg - x.bg;
  d.segment<3>(kErrBa) = y.ba - x.ba;
  return d;
}

void save_state(const FilterState& s, FilterState& saved) { saved = s; }

bool restore_if_not_finite(FilterState& s, const FilterState& saved) {
  if (is_finite(s)) return false;
  s = saved;
  return true;
}

int FilterState::landmark_index(std::uint64_t id) const {
  for (std::size_t j = 0; j < landmarks.size(); ++j)
    if (landmarks[j].id == id) return static_cast<int>(j);
  return -1;
}

void symmetrize(Eigen::MatrixXd& P) {
  const Eigen::Index n = P.rows();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) P(i, j) = P(j, i) = 0.5 * (P(i, j) + P(j, i));
}

bool condition_covariance(Eigen::MatrixXd& P, double min_var) {
  symmetrize(P);
  bool fixed = false;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (!(P(i, i) >= min_var)) {
      P(i, i) = min_var;
      fixed = true;
    }
  }
  return fixed;
}

bool is_finite(const FilterState& s) {
  const ImuState& x = s.imu;
  if (!x.q_W_B.coeffs().allFinite() || !x.p_W_B.allFinite() || !x.v_W_B.allFinite() ||
      !x.bg.allFinite() || !x.ba.allFinite() || !std::isfinite(s.td_s))
    return false;
  for (const Clone& c : s.clones)
    if (!c.q_W_B.coeffs().allFinite() || !c.p_W_B.allFinite()) return false;
  for (const Landmark& l : s.landmarks)
    if (!l.p_W.allFinite()) return false;
  return s.P.allFinite();
}

}  // namespace vifault::vio
