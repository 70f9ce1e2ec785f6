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
  s_.P = initial_covariance(cfg_.init_sigma);
}

void Msckf::initialize(const ImuState& x0) {
  initialize(x0, initial_covariance(cfg_.given_init_sigma));
}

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
  remove_block(s_.P, s_.clone_offset(0), kCloneDim);
  s_.clones.erase(s_.clones.begin());
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto& v = it->second;
    v.erase(std::remove_if(v.begin(), v.end(), [&](const TrackObs& o) { return o.t_ns == t_old; }),
            v.end());
    it = v.empty() ? tracks_.erase(it) : std::next(it);
  }
}

void Msckf::slam_update(const std::vector<std::vector<SlamObs>>& obs, FrameHealth& h) {
  const int L = s_.n_landmarks();
  if (L == 0 || s_.clones.empty()) return;
  const Clone& c = s_.clones.back();
  const int co = s_.clone_offset(static_cast<int>(s_.clones.size()) - 1);
  const double sigma2 = cfg_.sigma_px * cfg_.sigma_px;
  struct Meas {
    int j;
    int rows;
    Eigen::Matrix<double, 4, 9> H;  ///< columns: clone [dtheta dp], landmark dp_f
    Eigen::Vector4d r;
  };
  std::vector<Meas> meas;
  for (int j = 0; j < L; ++j) {
    Landmark& l = s_.landmarks[static_cast<std::size_t>(j)];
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
    Ps.topLeftCorner<6, 6>() = s_.P.block<6, 6>(co, co);
    Ps.topRightCorner<6, 3>() = s_.P.block<6, 3>(co, lo);
    Ps.bottomLeftCorner<3, 6>() = s_.P.block<3, 6>(lo, co);
    Ps.bottomRightCorner<3, 3>() = s_.P.block<3, 3>(lo, lo);
    const auto Hm = mj.H.topRows(mj.rows);
    Eigen::MatrixXd S = Hm * Ps * Hm.transpose();
    S.diagonal().array() += sigma2;
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    const Eigen::VectorXd rm = mj.r.head(mj.rows);
    const double chi2 =
        llt.info() == Eigen::Success ? rm.dot(llt.solve(rm)) : std::numeric_limits<double>::infinity();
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
    if (ekf_update_information(s_.P, cols, J, b, ws_)) apply_correction(s_, ws_.dx);
  }
  for (int j = L - 1; j >= 0; --j)
    if (s_.landmarks[static_cast<std::size_t>(j)].gate_failures >= cfg_.slam_max_gate_failures)
      remove_landmark(j);
}

bool Msckf::add_landmark(const PendingLandmark& pl) {
  std::vector<int> cols;
  for (int id : pl.clone_ids)
    for (int k = 0; k < kCloneDim; ++k) cols.push_back(s_.clone_offset(id) + k);
  // Depth quality: the initial sigma against the distance from the newest left camera.
  const Clone& newest = s_.clones.back();
  const Vec3 c_W = newest.p_W_B + newest.q_W_B * rig_.cam[0].T_B_C.p;
  const auto well_conditioned = [&](const Eigen::Vector3d& d, const Eigen::Matrix3d& P_ff) {
    return std::sqrt(std::max(0.0, P_ff.trace())) <=
           cfg_.slam_max_relative_sigma * (pl.p_W + d - c_W).norm();
  };
  Eigen::Vector3d df;
  if (!insert_landmark(s_.P, cols, pl.top, cfg_.sigma_px * cfg_.sigma_px,
                       FilterState::landmark_offset(s_.n_landmarks()), pl.dx_c, df,
                       well_conditioned))
    return false;
  Landmark l;
  l.id = pl.id;
  l.p_W = l.p_fej = pl.p_W + df;
  s_.landmarks.push_back(l);
  return true;
}

void Msckf::remove_landmark(int j) {
  remove_block(s_.P, FilterState::landmark_offset(j), kLandmarkDim);
  s_.landmarks.erase(s_.landmarks.begin() + j);
}

void Msckf::update(const std::vector<std::uint64_t>& ids_in, TimeNs t_now, FrameHealth& h) {
  struct Used {
    std::vector<int> clone_ids;
    Eigen::MatrixXd J_f;  ///< information of the projected rows, compact over clone_ids
    Eigen::VectorXd b_f;
  };
  // Longest tracks first, capped.
  std::vector<std::pair<int, std::uint64_t>> order;
  for (auto id : ids_in) order.emplace_back(-static_cast<int>(tracks_[id].size()), id);
  std::sort(order.begin(), order.end());
  if (static_cast<int>(order.size()) > cfg_.max_features_per_update)
    order.resize(static_cast<std::size_t>(cfg_.max_features_per_update));

  const double sigma2 = cfg_.sigma_px * cfg_.sigma_px;
  const int L = s_.n_landmarks();
  const std::size_t free_slots =
      static_cast<std::size_t>(std::max(0, cfg_.max_slam_landmarks - L));
  std::vector<Used> used;
  std::vector<PendingLandmark> pending;
  std::vector<WindowObservation> obs;
  Eigen::MatrixXd H_x, H_f;
  Eigen::VectorXd r;
  int rows = 0;
  double sum_r2 = 0.0, sum_chi = 0.0;
  int n_r = 0;
  for (const auto& [neg, id] : order) {
    obs.clear();
    const auto& track = tracks_[id];
    for (const TrackObs& o : track) {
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
    if (!feature_jacobian(s_.clones, rig_, obs, p_W, cfg_.fej, u.clone_ids, H_x, H_f, r)) {
      ++h.n_triangulation_failed;
      continue;
    }
    const double r2 = r.squaredNorm();
    if (std::sqrt(r2 / static_cast<double>(obs.size())) > cfg_.max_reprojection_px) {
      ++h.n_reprojection_failed;
      continue;
    }
    const int dof = static_cast<int>(r.size()) - 3;
    const double chi2 = feature_chi2(s_.P, obs, u.clone_ids, H_x, H_f, r, sigma2, L);
    if (!(chi2 <= cfg_.chi2_multiplier * chi2_95(dof))) {
      ++h.n_gated;
      continue;
    }
    // Still tracked over the whole window: a SLAM landmark if there is room.
    const bool to_slam = pending.size() < free_slots && track.back().t_ns == t_now &&
                         n_clones == static_cast<int>(s_.clones.size());
    if (!projected_information(obs, u.clone_ids, H_x, H_f, r, u.J_f, u.b_f)) {
      ++h.n_triangulation_failed;
      continue;
    }
    if (to_slam) {  // the three range rows initialize the landmark after the update
      RangeRows top;
      nullspace_project(H_f, H_x, r, &top);
      pending.push_back({id, p_W, u.clone_ids, std::move(top)});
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
  const int n_cl = static_cast<int>(s_.clones.size());
  const Eigen::Index nc = kCloneDim * n_cl;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(nc, nc);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nc);
  for (const Used& u : used) {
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
  std::vector<int> cols(static_cast<std::size_t>(nc));
  for (int k = 0; k < nc; ++k) cols[static_cast<std::size_t>(k)] = s_.clone_offset(0) + k;
  if (!ekf_update_information(s_.P, cols, J, b, ws_)) return;
  apply_correction(s_, ws_.dx);
  // New landmarks from the posterior (insert_landmark: p_f = p_tri + R^-1 (r1 - H1 dx_c)).
  // Every dx_c is read first: each insertion moves the clones' offsets by three.
  for (PendingLandmark& pl : pending) {
    pl.dx_c.resize(kCloneDim * static_cast<Eigen::Index>(pl.clone_ids.size()));
    for (std::size_t a = 0; a < pl.clone_ids.size(); ++a)
      pl.dx_c.segment<kCloneDim>(kCloneDim * static_cast<Eigen::Index>(a)) =
          ws_.dx.segment<kCloneDim>(s_.clone_offset(pl.clone_ids[a]));
  }
  for (const PendingLandmark& pl : pending)
    if (add_landmark(pl)) ++h.n_slam_new;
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
    if (auto x = static_initialize(imu_, f.t_ns, cfg_, imu_calib_.rate_hz))
      initialize(*x, initial_covariance(cfg_.init_sigma));
    if (!initialized_ && cfg_.static_init_timeout_s > 0.0 &&
        f.t_ns - first_frame_t_ns_ >= s_to_ns(cfg_.static_init_timeout_s)) {
      // No rest period (e.g. a gyro fault from the start): a real device must start anyway.
      MsckfConfig relaxed = cfg_;
      relaxed.static_max_accel_std = std::numeric_limits<double>::infinity();
      relaxed.static_max_gyro_std = std::numeric_limits<double>::infinity();
      if (auto x = static_initialize(imu_, f.t_ns, relaxed, imu_calib_.rate_hz)) {
        initialize(*x, initial_covariance(cfg_.init_sigma));
        h.flags |= kFlagForcedInit;
      }
    }
    if (!initialized_) {
      h.mode = Mode::kUninitialized;
      return make_result(h);
    }
  }
  before_ = s_;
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
    std::vector<std::vector<SlamObs>> slam_obs(s_.landmarks.size());
    for (const auto& [id, o] : valid) {
      const int li = s_.landmark_index(id);
      if (li >= 0) {
        auto& v = slam_obs[static_cast<std::size_t>(li)];
        if (v.empty() || v.back().cam < o.cam) v.push_back({o.cam, o.uv});
        continue;
      }
      auto& v = tracks_[id];
      if (!v.empty() && v.back().t_ns == o.t_ns && v.back().cam >= o.cam) continue;  // duplicate
      v.push_back(o);
    }
    // Landmarks not seen in this frame leave the state (marginalized).
    for (int j = s_.n_landmarks() - 1; j >= 0; --j) {
      if (!slam_obs[static_cast<std::size_t>(j)].empty()) continue;
      remove_landmark(j);
      slam_obs.erase(slam_obs.begin() + j);
    }
    slam_update(slam_obs, h);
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
    update(candidates, f.t_ns, h);
    for (auto id : candidates) tracks_.erase(id);
    if (marg) marginalize_oldest();
    if (h.mode == Mode::kImuOnly) h.mode = Mode::kVisualInertial;
  }
  guard(h, before_);
  h.n_slam = s_.n_landmarks();
  FrameResult res = make_result(h);
  res.update_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace vifault::vio
