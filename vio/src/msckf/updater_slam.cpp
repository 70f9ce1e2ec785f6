#include "updater_slam.hpp"

#include <limits>

#include <Eigen/Cholesky>

namespace vifault::vio {

void UpdaterSlam::update(FilterState& s, const std::vector<std::vector<SlamObs>>& obs,
                         FrameHealth& h) {
  const int L = s.n_landmarks();
  if (L == 0 || s.clones.empty()) return;
  const Clone& c = s.clones.back();
  const int co = s.clone_offset(static_cast<int>(s.clones.size()) - 1);
  const double sigma2 = cfg_.sigma_px * cfg_.sigma_px;
  struct Meas {
    int j;
    int rows;
    Eigen::Matrix<double, 4, 9> H;  ///< columns: clone [dtheta dp], landmark dp_f
    Eigen::Vector4d r;
  };
  std::vector<Meas> meas;
  for (int j = 0; j < L; ++j) {
    Landmark& l = s.landmarks[static_cast<std::size_t>(j)];
    const auto& oj = obs[static_cast<std::size_t>(j)];
    if (oj.empty() || oj.size() > 2) continue;
    Meas mj;
    mj.j = j;
    mj.rows = 2 * static_cast<int>(oj.size());
    mj.H.setZero();
    mj.r.setZero();
    bool ok = true;
    Eigen::Matrix<double, 2, 6> Hc;
    Eigen::Matrix<double, 2, 3> Hf;
    Vec2 rk;
    for (std::size_t k = 0; k < oj.size() && ok; ++k) {
      // Jacobian at the first estimates of the clone and the landmark.
      ok = observation_jacobian(c, rig_, oj[k].cam, oj[k].uv, l.p_W, cfg_.fej ? l.p_fej : l.p_W,
                                cfg_.fej, Hc, Hf, rk);
      const int row = 2 * static_cast<int>(k);
      mj.H.block<2, 6>(row, 0) = Hc;
      mj.H.block<2, 3>(row, 6) = Hf;
      mj.r.segment<2>(row) = rk;
    }
    if (!ok || !mj.H.allFinite() || !mj.r.allFinite()) {
      ++l.gate_failures;
      continue;
    }
    // Gate on the 9 states involved.
    const int lo = FilterState::landmark_offset(j);
    Eigen::Matrix<double, 9, 9> Ps;
    Ps.topLeftCorner<6, 6>() = s.P.block<6, 6>(co, co);
    Ps.topRightCorner<6, 3>() = s.P.block<6, 3>(co, lo);
    Ps.bottomLeftCorner<3, 6>() = s.P.block<3, 6>(lo, co);
    Ps.bottomRightCorner<3, 3>() = s.P.block<3, 3>(lo, lo);
    const auto Hm = mj.H.topRows(mj.rows);
    Eigen::MatrixXd S = Hm * Ps * Hm.transpose();
    S.diagonal().array() += sigma2;
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    const Eigen::VectorXd rm = mj.r.head(mj.rows);
    const double chi2 = llt.info() == Eigen::Success ? rm.dot(llt.solve(rm))
                                                     : std::numeric_limits<double>::infinity();
    if (!(chi2 <= cfg_.chi2_multiplier * chi2_95(mj.rows))) {
      ++l.gate_failures;
      ++h.n_slam_gated;
      continue;
    }
    l.gate_failures = 0;
    meas.push_back(mj);
  }
  h.n_slam_used = static_cast<int>(meas.size());
  if (!meas.empty()) {
    // Information form over [used landmarks..., newest clone].
    const int M = static_cast<int>(meas.size()), nc = 3 * M + kCloneDim;
    std::vector<int> cols;
    cols.reserve(static_cast<std::size_t>(nc));
    for (const Meas& m : meas)
      for (int k = 0; k < 3; ++k) cols.push_back(FilterState::landmark_offset(m.j) + k);
    for (int k = 0; k < kCloneDim; ++k) cols.push_back(co + k);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(nc, nc);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(nc);
    for (int a = 0; a < M; ++a) {
      const Meas& m = meas[static_cast<std::size_t>(a)];
      const auto Hc = m.H.topLeftCorner(m.rows, 6);
      const auto Hf = m.H.block(0, 6, m.rows, 3);
      const auto r = m.r.head(m.rows);
      J.block<3, 3>(3 * a, 3 * a) += Hf.transpose() * Hf;
      J.block<3, 6>(3 * a, 3 * M) += Hf.transpose() * Hc;
      J.block<6, 3>(3 * M, 3 * a) += Hc.transpose() * Hf;
      J.block<6, 6>(3 * M, 3 * M) += Hc.transpose() * Hc;
      b.segment<3>(3 * a) += Hf.transpose() * r;
      b.tail<6>() += Hc.transpose() * r;
    }
    J /= sigma2;
    b /= sigma2;
    update_information(s, cols, J, b, ws_);
  }
  for (int j = L - 1; j >= 0; --j)
    if (s.landmarks[static_cast<std::size_t>(j)].gate_failures >= cfg_.slam_max_gate_failures)
      remove_landmark(s, j);
}

}  // namespace vifault::vio
