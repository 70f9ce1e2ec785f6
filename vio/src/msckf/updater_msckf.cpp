#include "updater_msckf.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Cholesky>

namespace vifault::vio {

bool UpdaterMsckf::add_landmark(FilterState& s, const PendingLandmark& pl) const {
  // Depth quality: the initial sigma against the distance from the newest left camera.
  const Clone& newest = s.clones.back();
  const Vec3 c_W = newest.p_W_B + newest.q_W_B * rig_.cam[0].T_B_C.p;
  const auto well_conditioned = [&](const Eigen::Vector3d& d, const Eigen::Matrix3d& P_ff) {
    return std::sqrt(std::max(0.0, P_ff.trace())) <=
           cfg_.slam_max_relative_sigma * (pl.p_W + d - c_W).norm();
  };
  return vio::add_landmark(s, pl.id, pl.p_W, pl.clone_ids, pl.top, cfg_.sigma_px * cfg_.sigma_px,
                           pl.dx_c, well_conditioned);
}

void UpdaterMsckf::compute_offset_score(const FilterState& s, const Eigen::MatrixXd& J) {
  // Directions over the clones' errors: the offset's (each clone's td_dir) and a gyro bias
  // error's, which turns clone i by R_i (t_i - t_now) per rad/s in the body frame. The score
  // along the offset is taken with the bias directions eliminated (the efficient score), so a
  // bias the filter has not followed yet is not read as an offset.
  const int n_cl = static_cast<int>(s.clones.size());
  const Eigen::Index nc = kCloneDim * n_cl;
  Eigen::Matrix<double, Eigen::Dynamic, 4> D = Eigen::Matrix<double, Eigen::Dynamic, 4>::Zero(nc, 4);
  const TimeNs t_now = s.clones.back().t_ns;
  for (int i = 0; i < n_cl; ++i) {
    const Clone& c = s.clones[static_cast<std::size_t>(i)];
    D.block<kCloneDim, 1>(kCloneDim * i, 0) = c.td_dir;
    D.block<3, 3>(kCloneDim * i, 1) = c.q_W_B.toRotationMatrix() * ns_to_s(c.t_ns - t_now);
  }
  if (D.col(0).isZero(0.0)) return;
  // ws_ holds M = I + J P_cc of the prior and X = M^-1 [J P_c: | b]: per direction d,
  // d^T H^T S^-1 r = d^T M^-1 b and d^T H^T S^-1 H d' = d^T M^-1 J d'.
  const Eigen::Matrix<double, 4, 1> g = D.transpose() * ws_.X.col(ws_.X.cols() - 1);
  Eigen::Matrix<double, 4, 4> A = D.transpose() * ws_.lu.solve(J * D);
  A = (0.5 * (A + A.transpose())).eval();
  Eigen::Matrix3d Ann = A.bottomRightCorner<3, 3>();
  Ann.diagonal().array() += 1e-12 * std::max(Ann.trace(), 1e-300);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(Ann);
  if (ldlt.info() != Eigen::Success) return;
  const Eigen::Vector3d a_n = A.block<3, 1>(1, 0);
  const double info = A(0, 0) - a_n.dot(ldlt.solve(a_n));
  const double gs = g(0) - a_n.dot(ldlt.solve(g.tail<3>()));
  if (!(info > 0.0) || !std::isfinite(gs)) return;
  score_.g = gs;
  score_.information = info;
}

std::vector<std::uint64_t> UpdaterMsckf::longest_first(const TrackDatabase& tracks,
                                                        const std::vector<std::uint64_t>& ids,
                                                        int cap) {
  std::vector<std::pair<int, std::uint64_t>> order;
  for (auto id : ids) order.emplace_back(-static_cast<int>(tracks.track(id).size()), id);
  std::sort(order.begin(), order.end());
  if (static_cast<int>(order.size()) > cap) order.resize(static_cast<std::size_t>(cap));
  std::vector<std::uint64_t> out;
  out.reserve(order.size());
  for (const auto& [neg, id] : order) out.push_back(id);
  return out;
}

bool UpdaterMsckf::use_track(const FilterState& s, const std::vector<TrackObs>& track,
                             double sigma2, UsedTrack& u, FrameHealth& h) {
  obs_.clear();
  for (const TrackObs& o : track) {
    const auto it = std::lower_bound(s.clones.begin(), s.clones.end(), o.t_ns,
                                     [](const Clone& c, TimeNs t) { return c.t_ns < t; });
    if (it == s.clones.end() || it->t_ns != o.t_ns) continue;
    obs_.push_back({static_cast<int>(it - s.clones.begin()), o.cam, o.uv, o.m});
  }
  u.n_clones = 0;
  for (std::size_t j = 0; j < obs_.size(); ++j)
    if (j == 0 || obs_[j].clone != obs_[j - 1].clone) ++u.n_clones;
  if (u.n_clones < cfg_.min_track_clones) return false;
  if (triangulate(s.clones, rig_, obs_, tri_, u.p_W) != TriangulationStatus::kOk) {
    ++h.n_triangulation_failed;
    return false;
  }
  if (!feature_jacobian(s.clones, rig_, obs_, u.p_W, cfg_.fej, u.clone_ids, H_x_, H_f_, r_)) {
    ++h.n_triangulation_failed;
    return false;
  }
  u.r2 = r_.squaredNorm();
  u.n_obs = static_cast<int>(obs_.size());
  if (std::sqrt(u.r2 / static_cast<double>(obs_.size())) > cfg_.max_reprojection_px) {
    ++h.n_reprojection_failed;
    return false;
  }
  u.dof = static_cast<int>(r_.size()) - 3;
  u.chi2 = feature_chi2(s.P, obs_, u.clone_ids, H_x_, H_f_, r_, sigma2, s.n_landmarks());
  if (!(u.chi2 <= cfg_.chi2_multiplier * chi2_95(u.dof))) {
    ++h.n_gated;
    return false;
  }
  if (!projected_information(obs_, u.clone_ids, H_x_, H_f_, r_, u.J_f, u.b_f)) {
    ++h.n_triangulation_failed;
    return false;
  }
  return true;
}

void UpdaterMsckf::information(const FilterState& s, const std::vector<UsedTrack>& used,
                               double sigma2, Eigen::MatrixXd& J, Eigen::VectorXd& b) {
  const int n_cl = static_cast<int>(s.clones.size());
  const Eigen::Index nc = kCloneDim * n_cl;
  J = Eigen::MatrixXd::Zero(nc, nc);
  b = Eigen::VectorXd::Zero(nc);
  for (const UsedTrack& u : used) {
    const Eigen::MatrixXd& Jf = u.J_f;
    const Eigen::VectorXd& bf = u.b_f;
    const std::size_t k = u.clone_ids.size();
    for (std::size_t a = 0; a < k; ++a) {
      const Eigen::Index oa = kCloneDim * static_cast<Eigen::Index>(u.clone_ids[a]);
      b.segment<kCloneDim>(oa) += bf.segment<kCloneDim>(kCloneDim * static_cast<Eigen::Index>(a));
      for (std::size_t c = 0; c < k; ++c)
        J.block<kCloneDim, kCloneDim>(oa, kCloneDim * static_cast<Eigen::Index>(u.clone_ids[c])) +=
            Jf.block<kCloneDim, kCloneDim>(kCloneDim * static_cast<Eigen::Index>(a),
                                           kCloneDim * static_cast<Eigen::Index>(c));
    }
  }
  J /= sigma2;
  b /= sigma2;
}

void UpdaterMsckf::update(FilterState& s, const TrackDatabase& tracks,
                          const std::vector<std::uint64_t>& ids_in, TimeNs t_now_ns,
                          FrameHealth& h) {
  score_ = OffsetScore{};
  const double sigma2 = cfg_.sigma_px * cfg_.sigma_px;
  const int L = s.n_landmarks();
  const std::size_t free_slots = static_cast<std::size_t>(std::max(0, cfg_.max_slam_landmarks - L));
  std::vector<UsedTrack> used;
  std::vector<PendingLandmark> pending;
  int rows = 0;
  double sum_r2 = 0.0, sum_chi = 0.0;
  int n_r = 0;
  for (const std::uint64_t id : longest_first(tracks, ids_in, cfg_.max_features_per_update)) {
    const auto& track = tracks.track(id);
    UsedTrack u;
    if (!use_track(s, track, sigma2, u, h)) continue;
    // Still tracked over the whole window: a SLAM landmark if there is room; the three range
    // rows initialize it after the update.
    if (pending.size() < free_slots && track.back().t_ns == t_now_ns &&
        u.n_clones == static_cast<int>(s.clones.size())) {
      RangeRows top;
      nullspace_project(H_f_, H_x_, r_, &top);
      pending.push_back({id, u.p_W, u.clone_ids, std::move(top)});
    }
    sum_r2 += u.r2;
    n_r += 2 * u.n_obs;
    sum_chi += u.chi2 / u.dof;
    rows += u.dof;
    used.push_back(std::move(u));
  }
  h.n_used = static_cast<int>(used.size());
  h.n_rows = rows;
  if (used.empty()) return;
  h.innovation_rms_px = std::sqrt(sum_r2 / n_r);
  h.chi2_mean = sum_chi / static_cast<double>(used.size());
  // Information form over the clone columns: J = sum H^T H / sigma2, b = sum H^T r / sigma2.
  Eigen::MatrixXd J;
  Eigen::VectorXd b;
  information(s, used, sigma2, J, b);
  std::vector<int> cols(static_cast<std::size_t>(J.rows()));
  for (int k = 0; k < J.rows(); ++k) cols[static_cast<std::size_t>(k)] = s.clone_offset(0) + k;
  if (!update_information(s, cols, J, b, ws_)) return;
  compute_offset_score(s, J);
  // New landmarks from the posterior (insert_landmark: p_f = p_tri + R^-1 (r1 - H1 dx_c)).
  // Every dx_c is read first: each insertion moves the clones' offsets by three.
  for (PendingLandmark& pl : pending) {
    pl.dx_c.resize(kCloneDim * static_cast<Eigen::Index>(pl.clone_ids.size()));
    for (std::size_t a = 0; a < pl.clone_ids.size(); ++a)
      pl.dx_c.segment<kCloneDim>(kCloneDim * static_cast<Eigen::Index>(a)) =
          ws_.dx.segment<kCloneDim>(s.clone_offset(pl.clone_ids[a]));
  }
  for (const PendingLandmark& pl : pending)
    if (add_landmark(s, pl)) ++h.n_slam_new;
}

}  // namespace vifault::vio
