#include "vifault/vio/msckf.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "vifault/vio/init.hpp"
#include "vifault/vio/propagator.hpp"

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

bool finite_sample(const ImuSample& s, const MsckfConfig& c) {
  return s.omega_B.allFinite() && s.a_B.allFinite() &&
         s.omega_B.cwiseAbs().maxCoeff() <= c.max_imu_abs_gyro &&
         s.a_B.cwiseAbs().maxCoeff() <= c.max_imu_abs_accel;
}

}  // namespace

Msckf::Msckf(const MsckfConfig& cfg, const CameraCalib& cam0, const CameraCalib& cam1,
             const ImuCalib& imu)
    : cfg_(cfg), rig_(cam0, cam1), imu_calib_(imu), noise_(imu.noise) {
  noise_.gyro_noise_density *= cfg.imu_noise_scale;
  noise_.gyro_random_walk *= cfg.imu_noise_scale;
  noise_.accel_noise_density *= cfg.imu_noise_scale;
  noise_.accel_random_walk *= cfg.imu_noise_scale;
  s_.P = initial_covariance(cfg_);
}

void Msckf::initialize(const ImuState& x0) { initialize(x0, initial_covariance(cfg_)); }

void Msckf::initialize(const ImuState& x0, const Mat15& P0) {
  s_ = FilterState();
  s_.imu = x0;
  s_.imu.q_W_B.normalize();
  s_.q_fej = s_.imu.q_W_B;
  s_.p_fej = s_.imu.p_W_B;
  s_.v_fej = s_.imu.v_W_B;
  s_.P = P0;
  tracks_.clear();
  initialized_ = true;
}

bool Msckf::add_imu(const ImuSample& s) {
  if (!finite_sample(s, cfg_)) {
    pending_flags_ |= kFlagImuNonFinite;
    return false;
  }
  if (!imu_.empty() && s.t_ns <= imu_.back().t_ns) {
    pending_flags_ |= kFlagImuOutOfOrder;
    return false;
  }
  imu_.push_back(s);
  // Bound memory whatever the input (no frames, no initialization).
  const TimeNs keep = s_to_ns(cfg_.static_window_s + 2.0);
  while (imu_.size() > 2 && imu_.front().t_ns < s.t_ns - keep &&
         (!initialized_ || imu_[1].t_ns <= s_.imu.t_ns))
    imu_.pop_front();
  return true;
}

void Msckf::prune_imu() {
  while (imu_.size() > 1 && imu_[1].t_ns <= s_.imu.t_ns) imu_.pop_front();
}

void Msckf::propagate_to(TimeNs t_ns, FrameHealth& h) {
  ImuState& x = s_.imu;
  if (t_ns <= x.t_ns) return;
  if (imu_.empty()) h.flags |= kFlagNoImu;
  const TimeNs gap_ns = s_to_ns(cfg_.imu_gap_max_s);
  auto by_t = [](const ImuSample& s, TimeNs t) { return s.t_ns < t; };
  // Segment boundaries: the state time, every sample strictly inside, the target time.
  std::vector<TimeNs> nodes{x.t_ns};
  for (auto it = std::upper_bound(imu_.begin(), imu_.end(), x.t_ns,
                                  [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
       it != imu_.end() && it->t_ns < t_ns; ++it)
    nodes.push_back(it->t_ns);
  nodes.push_back(t_ns);

  Mat15 Phi_tot = Mat15::Identity(), Q_tot = Mat15::Zero(), Phi, Qd;
  bool fallback = false;
  for (std::size_t k = 0; k + 1 < nodes.size(); ++k) {
    const TimeNs ta = nodes[k], tb = nodes[k + 1];
    const double dt = ns_to_s(tb - ta);
    // prev: last sample at or before ta; next: first sample at or after tb.
    const auto it_next = std::lower_bound(imu_.begin(), imu_.end(), tb, by_t);
    const ImuSample* next = it_next != imu_.end() ? &*it_next : nullptr;
    auto it_prev = std::upper_bound(imu_.begin(), imu_.end(), ta,
                                    [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
    const ImuSample* prev = it_prev != imu_.begin() ? &*(it_prev - 1) : nullptr;
    FejStart fs;
    const FejStart* fej = nullptr;
    if (k == 0 && cfg_.fej) {
      fs.q_W_B = s_.q_fej;
      fs.dp = x.p_W_B - s_.p_fej;
      fs.dv = x.v_W_B - s_.v_fej;
      fej = &fs;
    }
    if (prev && next) h.imu_gap_s = std::max(h.imu_gap_s, ns_to_s(next->t_ns - prev->t_ns));
    if (prev && next && next->t_ns - prev->t_ns <= gap_ns) {
      const double span = static_cast<double>(next->t_ns - prev->t_ns);
      auto lerp = [&](TimeNs t, const Vec3& a, const Vec3& b) {
        const double u = span > 0.0 ? static_cast<double>(t - prev->t_ns) / span : 0.0;
        return Vec3(a + u * (b - a));
      };
      imu_step(x, lerp(ta, prev->omega_B, next->omega_B), lerp(tb, prev->omega_B, next->omega_B),
               lerp(ta, prev->a_B, next->a_B), lerp(tb, prev->a_B, next->a_B), dt, noise_, &Phi,
               &Qd, fej);
    } else if (prev && !next && tb - prev->t_ns <= gap_ns) {
      imu_step(x, prev->omega_B, prev->omega_B, prev->a_B, prev->a_B, dt, noise_, &Phi, &Qd,
               fej);
    } else {
      fallback = true;
      h.imu_gap_s = std::max(h.imu_gap_s, ns_to_s((next ? next->t_ns : tb) - (prev ? prev->t_ns : ta)));
      fallback_step(x, prev ? prev->omega_B : x.bg, dt, cfg_.fallback_accel_sigma,
                    cfg_.fallback_gyro_sigma, noise_, &Phi, &Qd);
    }
    Phi_tot = Phi * Phi_tot;
    Q_tot = Phi * Q_tot * Phi.transpose() + Qd;
  }
  x.t_ns = t_ns;
  if (fallback) h.flags |= kFlagImuGap;
  Eigen::MatrixXd& P = s_.P;
  const Eigen::Index n = P.rows(), nc = n - kImuDim;
  P.topLeftCorner<kImuDim, kImuDim>() =
      Phi_tot * P.topLeftCorner<kImuDim, kImuDim>() * Phi_tot.transpose() + Q_tot;
  if (nc > 0) {
    P.topRightCorner(kImuDim, nc) = (Phi_tot * P.topRightCorner(kImuDim, nc)).eval();
    P.bottomLeftCorner(nc, kImuDim) = P.topRightCorner(kImuDim, nc).transpose();
  }
  s_.q_fej = x.q_W_B;
  s_.p_fej = x.p_W_B;
  s_.v_fej = x.v_W_B;
  prune_imu();
}

void Msckf::augment_clone() {
  Clone c;
  c.t_ns = s_.imu.t_ns;
  c.q_W_B = c.q_fej = s_.imu.q_W_B;
  c.p_W_B = c.p_fej = s_.imu.p_W_B;
  Eigen::MatrixXd& P = s_.P;
  const Eigen::Index n = P.rows();
  Eigen::MatrixXd Q(n + kCloneDim, n + kCloneDim);
  Q.topLeftCorner(n, n) = P;
  Q.bottomLeftCorner(kCloneDim, n) = P.topRows(kCloneDim);
  Q.topRightCorner(n, kCloneDim) = P.leftCols(kCloneDim);
  Q.bottomRightCorner<kCloneDim, kCloneDim>() = P.topLeftCorner<kCloneDim, kCloneDim>();
  P.swap(Q);
  s_.clones.push_back(c);
}

void Msckf::marginalize_oldest() {
  const TimeNs t_old = s_.clones.front().t_ns;
  remove_block(s_.P, kImuDim, kCloneDim);
  s_.clones.erase(s_.clones.begin());
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto& v = it->second;
    v.erase(std::remove_if(v.begin(), v.end(), [&](const TrackObs& o) { return o.t_ns == t_old; }),
            v.end());
    it = v.empty() ? tracks_.erase(it) : std::next(it);
  }
}

void Msckf::update(const std::vector<std::uint64_t>& ids_in, FrameHealth& h) {
  struct Used {
    std::vector<int> clone_ids;
    Eigen::MatrixXd H_x;
    Eigen::VectorXd r;
  };
  // Longest tracks first, capped.
  std::vector<std::pair<int, std::uint64_t>> order;
  for (auto id : ids_in) order.emplace_back(-static_cast<int>(tracks_[id].size()), id);
  std::sort(order.begin(), order.end());
  if (static_cast<int>(order.size()) > cfg_.max_features_per_update)
    order.resize(static_cast<std::size_t>(cfg_.max_features_per_update));

  const double sigma2 = cfg_.sigma_px * cfg_.sigma_px;
  std::vector<Used> used;
  std::vector<WindowObservation> obs;
  Eigen::MatrixXd H_f;
  int rows = 0;
  double sum_r2 = 0.0, sum_chi = 0.0;
  int n_r = 0;
  for (const auto& [neg, id] : order) {
    obs.clear();
    for (const TrackObs& o : tracks_[id]) {
      const auto it = std::lower_bound(s_.clones.begin(), s_.clones.end(), o.t_ns,
                                       [](const Clone& c, TimeNs t) { return c.t_ns < t; });
      if (it == s_.clones.end() || it->t_ns != o.t_ns) continue;
      obs.push_back({static_cast<int>(it - s_.clones.begin()), o.cam, o.uv, o.m});
    }
    int n_clones = 0;
    for (std::size_t j = 0; j < obs.size(); ++j)
      if (j == 0 || obs[j].clone != obs[j - 1].clone) ++n_clones;
    if (n_clones < cfg_.min_track_clones) continue;
    Vec3 p_W;
    if (triangulate(s_.clones, rig_, obs, cfg_.triangulation_iterations, cfg_.min_depth_m,
                    cfg_.max_depth_m, cfg_.max_triangulation_cond,
                    p_W) != TriangulationStatus::kOk) {
      ++h.n_triangulation_failed;
      continue;
    }
    Used u;
    if (!feature_jacobian(s_.clones, rig_, obs, p_W, cfg_.fej, u.clone_ids, u.H_x, H_f, u.r)) {
      ++h.n_triangulation_failed;
      continue;
    }
    const double r2 = u.r.squaredNorm();
    if (std::sqrt(r2 / static_cast<double>(obs.size())) > cfg_.max_reprojection_px) {
      ++h.n_reprojection_failed;
      continue;
    }
    nullspace_project(H_f, u.H_x, u.r);
    const int dof = static_cast<int>(u.r.size());
    const double chi2 = mahalanobis(s_.P, u.clone_ids, u.H_x, u.r, sigma2);
    if (!(chi2 <= cfg_.chi2_multiplier * chi2_95(dof))) {
      ++h.n_gated;
      continue;
    }
    sum_r2 += r2;
    n_r += 2 * static_cast<int>(obs.size());
    sum_chi += chi2 / dof;
    rows += dof;
    used.push_back(std::move(u));
  }
  h.n_used = static_cast<int>(used.size());
  h.n_rows = rows;
  if (used.empty()) return;
  h.innovation_rms_px = std::sqrt(sum_r2 / n_r);
  h.chi2_mean = sum_chi / static_cast<double>(used.size());
  // Information form over the clone columns: J = sum H^T H / sigma2, b = sum H^T r / sigma2.
  const Eigen::Index nc = s_.dim() - kImuDim;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(nc, nc);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nc);
  Eigen::MatrixXd Jf;
  for (const Used& u : used) {
    Jf.noalias() = u.H_x.transpose() * u.H_x;
    const Eigen::VectorXd bf = u.H_x.transpose() * u.r;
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
  const Eigen::VectorXd dx = ekf_update_information(s_.P, J, b);
  apply_correction(s_, dx);
}

void Msckf::guard(FrameHealth& h, const FilterState& before) {
  if (!is_finite(s_)) {
    s_ = before;
    h.flags |= kFlagUpdateReverted;
  }
  if (condition_covariance(s_.P)) h.flags |= kFlagCovarianceFixed;
  const double ps = std::sqrt(std::max(0.0, s_.P.block<3, 3>(3, 3).trace()));
  h.pos_sigma_m = ps;
  if (!(ps <= cfg_.max_position_sigma_m)) h.flags |= kFlagDiverged;
}

FrameResult Msckf::make_result(const FrameHealth& h) const {
  FrameResult r;
  r.t_ns = h.t_ns;
  r.initialized = initialized_;
  r.state = s_.imu;
  r.P_diag = s_.P.diagonal().head<kImuDim>();
  r.P_pose = s_.P.topLeftCorner<6, 6>();
  r.health = h;
  r.health.n_tracks = static_cast<int>(tracks_.size());
  return r;
}

FrameResult Msckf::process_frame(const FrameObservations& f) {
  const auto t_start = std::chrono::steady_clock::now();
  FrameHealth h;
  h.t_ns = f.t_ns;
  h.index = f.index;
  h.flags = pending_flags_;
  pending_flags_ = 0;
  h.n_obs = static_cast<int>(f.obs.size());
  if ((have_frame_ && f.t_ns <= last_frame_t_ns_) || (initialized_ && f.t_ns < s_.imu.t_ns)) {
    h.flags |= kFlagFrameOutOfOrder;
    h.mode = Mode::kRejected;
    return make_result(h);
  }
  if (!have_frame_) first_frame_t_ns_ = f.t_ns;
  have_frame_ = true;
  last_frame_t_ns_ = f.t_ns;
  if (!initialized_) {
    if (auto x = static_initialize(imu_, f.t_ns, cfg_, imu_calib_.rate_hz)) initialize(*x);
    if (!initialized_ && cfg_.static_init_timeout_s > 0.0 &&
        f.t_ns - first_frame_t_ns_ >= s_to_ns(cfg_.static_init_timeout_s)) {
      // No rest period (e.g. a gyro fault from the start): a real device must start anyway.
      MsckfConfig relaxed = cfg_;
      relaxed.static_max_accel_std = std::numeric_limits<double>::infinity();
      relaxed.static_max_gyro_std = std::numeric_limits<double>::infinity();
      if (auto x = static_initialize(imu_, f.t_ns, relaxed, imu_calib_.rate_hz)) {
        initialize(*x);
        h.flags |= kFlagForcedInit;
      }
    }
    if (!initialized_) {
      h.mode = Mode::kUninitialized;
      return make_result(h);
    }
  }
  const FilterState before = s_;
  propagate_to(f.t_ns, h);
  h.mode = (h.flags & kFlagImuGap) ? Mode::kImuFallback : Mode::kImuOnly;

  // Valid observations of this frame, one per (id, cam).
  std::vector<std::pair<std::uint64_t, TrackObs>> valid;
  valid.reserve(f.obs.size());
  for (const FeatureObservation& o : f.obs) {
    Vec2 m;
    if ((o.cam != 0 && o.cam != 1) || !o.uv.allFinite() || !rig_.cam[o.cam].model.unproject(o.uv, m) ||
        !m.allFinite()) {
      h.flags |= kFlagObsNonFinite;
      continue;
    }
    valid.push_back({o.id, TrackObs{f.t_ns, o.cam, o.uv, m}});
  }
  if (!valid.empty()) {
    augment_clone();
    for (const auto& [id, o] : valid) {
      auto& v = tracks_[id];
      if (!v.empty() && v.back().t_ns == o.t_ns && v.back().cam >= o.cam) continue;  // duplicate
      v.push_back(o);
    }
    const bool marg = static_cast<int>(s_.clones.size()) > cfg_.max_clones;
    const TimeNs t_old = s_.clones.front().t_ns;
    std::vector<std::uint64_t> candidates, lost;
    for (const auto& [id, v] : tracks_) {
      if (v.back().t_ns != f.t_ns) {
        lost.push_back(id);
        candidates.push_back(id);
      } else if (marg && v.front().t_ns == t_old) {
        candidates.push_back(id);
      }
    }
    h.n_candidates = static_cast<int>(candidates.size());
    update(candidates, h);
    for (auto id : candidates) tracks_.erase(id);
    if (marg) marginalize_oldest();
    if (h.mode == Mode::kImuOnly) h.mode = Mode::kVisualInertial;
  }
  guard(h, before);
  FrameResult res = make_result(h);
  res.update_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace vifault::vio
