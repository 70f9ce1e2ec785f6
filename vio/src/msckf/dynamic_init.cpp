#include "dynamic_init.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Dense>

#include "init.hpp"
#include "preintegration.hpp"

namespace vifault::vio {

InitFrame make_init_frame(const FrameObservations& f, const Rig& rig, const InitOptions& cfg) {
  InitFrame out;
  out.t_ns = f.t_ns;
  std::map<std::uint64_t, InitFrame::Point> by_id;
  for (const FeatureObservation& o : f.obs) {
    if ((o.cam != 0 && o.cam != 1) || !o.uv.allFinite()) continue;
    Vec2 m;
    if (!rig.cam[o.cam].model.unproject(o.uv, m) || !m.allFinite()) continue;
    InitFrame::Point& p = by_id[o.id];
    p.id = o.id;
    p.seen[o.cam] = true;
    p.m[o.cam] = m;
  }
  // The right camera in the left one; midpoint of the two rays d0 b0 = c1 + d1 b1.
  const Pose T_C0_C1 = rig.T_C_B[0] * rig.T_C_B[1].inverse();
  for (auto& [id, p] : by_id) {
    if (p.seen[0] && p.seen[1]) {
      const Vec3 b0 = p.m[0].homogeneous().normalized();
      const Vec3 b1 = (T_C0_C1.R() * p.m[1].homogeneous()).normalized();
      Eigen::Matrix<double, 3, 2> A;
      A << b0, -b1;
      const Eigen::Vector2d d = (A.transpose() * A).ldlt().solve(A.transpose() * T_C0_C1.p);
      const double z = 0.5 * (d[0] * b0 + T_C0_C1.p + d[1] * b1).z();
      if (d.allFinite() && z >= cfg.min_depth_m && z <= cfg.max_depth_m) p.depth = z;
    }
    out.points.push_back(p);
  }
  return out;
}

namespace {

/// The rows of one observation: A (2 x 6, on [v0 g0]) theta + B (2 x 3) P_f = y, times w.
struct ObsRows {
  int frame = 0, cam = 0;
  Vec2 m = Vec2::Zero();
  double w = 1.0;  ///< inverse depth
};

struct Feature {
  std::uint64_t id = 0;
  std::vector<ObsRows> obs;
  double depth0 = 0.0;  ///< first stereo depth seen (first weights)
  Vec3 P = Vec3::Zero();
};

using Vec6 = Eigen::Matrix<double, 6, 1>;

struct Fit {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Vec6 g = Vec6::Zero();
  int rows = 0;
};

/// Gauss-Newton's per-feature blocks, kept to back-substitute a step.
struct Block {
  Eigen::Matrix<double, 6, 3> HAB;
  Mat3 HBBi;  ///< the feature's own information, inverted
  Vec3 bB;
  bool used = false;
};

/// One alignment attempt, step by step: the IMU of the window, the features, the linear fit,
/// Gauss-Newton with free and then held gravity, and the state with its covariance. Every
/// step but the features' selection can refuse the window.
class Alignment {
 public:
  Alignment(const std::deque<InitFrame>& window, const Rig& rig, const InitOptions& cfg)
      : window_(window), rig_(rig), cfg_(cfg), K_(window.size()) {}

  /// The window spans dynamic_window_s.
  DynamicInitStatus check_window() {
    if (K_ < 3 || ns_to_s(window_.back().t_ns - window_.front().t_ns) < cfg_.dynamic_window_s)
      return DynamicInitStatus::kShortWindow;
    t0_ = window_.front().t_ns;
    tN_ = window_.back().t_ns;
    return DynamicInitStatus::kOk;
  }
  /// The IMU covers the window without gaps; preintegrates it at the frame times.
  DynamicInitStatus collect_imu(const std::deque<ImuSample>& imu, const ImuCalib& calib);
  /// Features seen in 3 frames or more, the most observed first, weighted by their stereo depth.
  void select_features();
  /// The linear fit, three rounds of reweighting and outlier removal.
  DynamicInitStatus linear_fit();
  /// Gauss-Newton on the reprojection errors from the linear solution: the linear rows carry
  /// the measured coordinates in their design matrix, which biases the scale low (5-8 % at
  /// walking speed on simulated tracks). Features are eliminated per feature as above. Then
  /// gravity held at |g|, and the velocity and the features refined with it.
  DynamicInitStatus refine();
  /// The fit's quality into `out`, then the state at the last frame with its covariance.
  DynamicInitStatus result(DynamicInitResult& out) const;

 private:
  void row_terms(const ObsRows& o, Eigen::Matrix<double, 2, 6>& A, Eigen::Matrix<double, 2, 3>& B,
                 Vec2& y) const;
  void build(Fit& fit, int& n_features) const;
  void back_substitute(const Vec6& theta, double gate2, double& ssr, int& n_obs);
  void linearize(const Vec6& th, Fit& f_out, double& ssr_out, int& n_out, int& nf_out);
  void step(Vec6& th, const Fit& f, bool hold_g);

  const std::deque<InitFrame>& window_;
  const Rig& rig_;
  const InitOptions& cfg_;
  const std::size_t K_;
  TimeNs t0_ = 0, tN_ = 0;  ///< the window's first and last frame
  std::vector<TimeNs> t_frames_;
  std::vector<Preintegrated> pre_;
  std::vector<Feature> feats_;
  std::vector<Block> blocks_;  ///< one per feature
  Fit fit_, fit_free_;
  int n_features_ = 0, n_obs_ = 0;
  double ssr_ = 0.0, fx_ = 0.0;
  Vec6 theta_ = Vec6::Zero(), held_ = Vec6::Zero();  ///< [v0 g0], free and with |g0| = g
  Vec3 g_free_ = Vec3::Zero(), g0_ = Vec3::Zero();
};

DynamicInitStatus Alignment::collect_imu(const std::deque<ImuSample>& imu,
                                         const ImuCalib& calib) {
  std::vector<ImuSample> s;
  const TimeNs margin = s_to_ns(cfg_.imu_gap_max_s);
  for (const ImuSample& x : imu) {
    if (x.t_ns < t0_ - margin || x.t_ns > tN_ + margin) continue;
    if (!s.empty() && x.t_ns - s.back().t_ns > margin) return DynamicInitStatus::kImuIncomplete;
    s.push_back(x);
  }
  if (s.size() < 2 || s.front().t_ns > t0_ || s.back().t_ns < tN_ ||
      static_cast<double>(s.size()) < 0.8 * ns_to_s(tN_ - t0_) * calib.rate_hz)
    return DynamicInitStatus::kImuIncomplete;
  t_frames_.resize(K_);
  for (std::size_t k = 0; k < K_; ++k) t_frames_[k] = window_[k].t_ns;
  pre_ = preintegrate(s, t_frames_, Vec3::Zero());
  return DynamicInitStatus::kOk;
}

void Alignment::select_features() {
  std::map<std::uint64_t, Feature> by_id;
  std::map<std::uint64_t, int> frames_seen;
  for (std::size_t k = 0; k < K_; ++k)
    for (const InitFrame::Point& p : window_[k].points) {
      Feature& f = by_id[p.id];
      f.id = p.id;
      ++frames_seen[p.id];
      if (f.depth0 == 0.0) f.depth0 = p.depth;
      for (int c = 0; c < 2; ++c)
        if (p.seen[c]) f.obs.push_back({static_cast<int>(k), c, p.m[c], 1.0});
    }
  for (auto& [id, f] : by_id)
    if (frames_seen[id] >= 3) feats_.push_back(std::move(f));
  std::stable_sort(feats_.begin(), feats_.end(), [](const Feature& a, const Feature& b) {
    return a.obs.size() > b.obs.size();
  });
  if (static_cast<int>(feats_.size()) > cfg_.dynamic_max_features)
    feats_.resize(static_cast<std::size_t>(cfg_.dynamic_max_features));
  const double default_depth = 3.0;
  for (Feature& f : feats_)
    for (ObsRows& o : f.obs) o.w = 1.0 / (f.depth0 > 0.0 ? f.depth0 : default_depth);
}

// Per frame and camera: M = R_CB R_k^T and the constant part of X. Inlined: the callers' sums
// contract (fused multiply-add) with its products, as they always did; a call changes bits.
[[gnu::always_inline]] inline void Alignment::row_terms(const ObsRows& o, Eigen::Matrix<double, 2, 6>& A,
                          Eigen::Matrix<double, 2, 3>& B, Vec2& y) const {
  const Pose& T_C_B = rig_.T_C_B[o.cam];
  const Mat3 M = T_C_B.R() * pre_[static_cast<std::size_t>(o.frame)].R.transpose();
  const double t = ns_to_s(t_frames_[static_cast<std::size_t>(o.frame)] - t0_);
  Eigen::Matrix<double, 2, 3> r;
  r << 1.0, 0.0, -o.m.x(), 0.0, 1.0, -o.m.y();
  const Eigen::Matrix<double, 2, 3> rM = r * M;
  B = o.w * rM;
  A << -o.w * t * rM, -o.w * 0.5 * t * t * rM;
  y = o.w * (rM * pre_[static_cast<std::size_t>(o.frame)].alpha - r * T_C_B.p);
}

// Builds the reduced (Schur) system; features whose own block is singular are skipped.
void Alignment::build(Fit& fit, int& n_features) const {
  fit = Fit();
  n_features = 0;
  for (const Feature& f : feats_) {
    if (f.obs.size() < 3) continue;
    Eigen::Matrix<double, 6, 6> HAA = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 3> HAB = Eigen::Matrix<double, 6, 3>::Zero();
    Mat3 HBB = Mat3::Zero();
    Vec6 bA = Vec6::Zero();
    Vec3 bB = Vec3::Zero();
    for (const ObsRows& o : f.obs) {
      Eigen::Matrix<double, 2, 6> A;
      Eigen::Matrix<double, 2, 3> B;
      Vec2 y;
      row_terms(o, A, B, y);
      HAA += A.transpose() * A;
      HAB += A.transpose() * B;
      HBB += B.transpose() * B;
      bA += A.transpose() * y;
      bB += B.transpose() * y;
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(HBB);
    if (!(es.eigenvalues()[0] > 1e-9 * es.eigenvalues()[2])) continue;
    const Mat3 HBBi = HBB.inverse();
    fit.H += HAA - HAB * HBBi * HAB.transpose();
    fit.g += bA - HAB * HBBi * bB;
    fit.rows += 2 * static_cast<int>(f.obs.size()) - 3;
    ++n_features;
  }
}

// Back-substitutes the features for theta, reweights by the new depths, and returns the
// squared reprojection errors [normalized^2] (outliers beyond `gate2` removed when > 0).
void Alignment::back_substitute(const Vec6& theta, double gate2, double& ssr, int& n_obs) {
  ssr = 0.0;
  n_obs = 0;
  for (Feature& f : feats_) {
    if (f.obs.size() < 3) continue;
    Mat3 HBB = Mat3::Zero();
    Vec3 bB = Vec3::Zero();
    for (const ObsRows& o : f.obs) {
      Eigen::Matrix<double, 2, 6> A;
      Eigen::Matrix<double, 2, 3> B;
      Vec2 y;
      row_terms(o, A, B, y);
      HBB += B.transpose() * B;
      bB += B.transpose() * (y - A * theta);
    }
    f.P = HBB.ldlt().solve(bB);
    std::vector<ObsRows> kept;
    for (ObsRows o : f.obs) {
      const std::size_t k = static_cast<std::size_t>(o.frame);
      const double t = ns_to_s(t_frames_[k] - t0_);
      const Vec3 p_k = t * theta.head<3>() + 0.5 * t * t * theta.tail<3>() + pre_[k].alpha;
      const Vec3 X = rig_.T_C_B[o.cam] * (pre_[k].R.transpose() * (f.P - p_k));
      if (!(X.z() > cfg_.min_depth_m)) continue;
      const double e2 = (X.head<2>() / X.z() - o.m).squaredNorm();
      if (gate2 > 0.0 && !(e2 <= gate2)) continue;
      o.w = 1.0 / X.z();
      ssr += e2;
      ++n_obs;
      kept.push_back(o);
    }
    f.obs = std::move(kept);
  }
}

DynamicInitStatus Alignment::linear_fit() {
  fx_ = rig_.cam[0].model.intrinsics()[0];
  const double gate2 = std::pow(cfg_.dynamic_outlier_px / fx_, 2);
  for (int round = 0; round < 3; ++round) {
    build(fit_, n_features_);
    if (n_features_ < cfg_.dynamic_min_features) return DynamicInitStatus::kFewFeatures;
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(fit_.H);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12))
      return DynamicInitStatus::kInconsistent;  // v0, g0 not determined by this window
    theta_ = ldlt.solve(fit_.g);
    if (!theta_.allFinite()) return DynamicInitStatus::kInconsistent;
    back_substitute(theta_, round == 0 ? 0.0 : gate2, ssr_, n_obs_);
    if (round == 0) back_substitute(theta_, gate2, ssr_, n_obs_);  // first weights were guesses
  }
  return DynamicInitStatus::kOk;
}

void Alignment::linearize(const Vec6& th, Fit& f_out, double& ssr_out, int& n_out,
                          int& nf_out) {
  f_out = Fit();
  ssr_out = 0.0;
  n_out = 0;
  nf_out = 0;
  for (std::size_t i = 0; i < feats_.size(); ++i) {
    Feature& f = feats_[i];
    Block& bl = blocks_[i];
    bl.used = false;
    if (f.obs.size() < 3) continue;
    Eigen::Matrix<double, 6, 6> HAA = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 3> HAB = Eigen::Matrix<double, 6, 3>::Zero();
    Mat3 HBB = Mat3::Zero();
    Vec6 bA = Vec6::Zero();
    Vec3 bB = Vec3::Zero();
    int n_f = 0;
    double ssr_f = 0.0;
    for (const ObsRows& o : f.obs) {
      const std::size_t k = static_cast<std::size_t>(o.frame);
      const double t = ns_to_s(t_frames_[k] - t0_);
      const Vec3 p_k = t * th.head<3>() + 0.5 * t * t * th.tail<3>() + pre_[k].alpha;
      const Pose& T_C_B = rig_.T_C_B[o.cam];
      const Mat3 M = T_C_B.R() * pre_[k].R.transpose();
      const Vec3 X = M * (f.P - p_k) + T_C_B.p;
      if (!(X.z() > cfg_.min_depth_m)) continue;
      const double iz = 1.0 / X.z();
      Eigen::Matrix<double, 2, 3> Jp;
      Jp << iz, 0.0, -X.x() * iz * iz, 0.0, iz, -X.y() * iz * iz;
      const Vec2 e = o.m - X.head<2>() * iz;
      const Eigen::Matrix<double, 2, 3> JB = Jp * M;
      Eigen::Matrix<double, 2, 6> JA;
      JA << -t * JB, -0.5 * t * t * JB;
      HAA += JA.transpose() * JA;
      HAB += JA.transpose() * JB;
      HBB += JB.transpose() * JB;
      bA += JA.transpose() * e;
      bB += JB.transpose() * e;
      ssr_f += e.squaredNorm();
      ++n_f;
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(HBB);
    if (n_f < 3 || !(es.eigenvalues()[0] > 1e-9 * es.eigenvalues()[2])) continue;
    bl.used = true;
    bl.HAB = HAB;
    bl.HBBi = HBB.inverse();
    bl.bB = bB;
    f_out.H += HAA - HAB * bl.HBBi * HAB.transpose();
    f_out.g += bA - HAB * bl.HBBi * bB;
    f_out.rows += 2 * n_f - 3;
    ssr_out += ssr_f;
    n_out += n_f;
    ++nf_out;
  }
}

void Alignment::step(Vec6& th, const Fit& f, bool hold_g) {
  Vec6 d = Vec6::Zero();
  if (hold_g)
    d.head<3>() = f.H.topLeftCorner<3, 3>().ldlt().solve(f.g.head<3>());
  else
    d = f.H.ldlt().solve(f.g);
  th += d;
  for (std::size_t i = 0; i < feats_.size(); ++i)
    if (blocks_[i].used)
      feats_[i].P += blocks_[i].HBBi * (blocks_[i].bB - blocks_[i].HAB.transpose() * d);
}

DynamicInitStatus Alignment::refine() {
  blocks_.resize(feats_.size());
  for (int it = 0; it < 5; ++it) {
    linearize(theta_, fit_, ssr_, n_obs_, n_features_);
    if (n_features_ < cfg_.dynamic_min_features) return DynamicInitStatus::kFewFeatures;
    step(theta_, fit_, false);
  }
  linearize(theta_, fit_, ssr_, n_obs_, n_features_);
  fit_free_ = fit_;  // its information gives the covariance
  g_free_ = theta_.tail<3>();
  g0_ = kGravity * g_free_.normalized();
  held_ = theta_;
  held_.tail<3>() = g0_;
  for (int it = 0; it < 3; ++it) {
    linearize(held_, fit_, ssr_, n_obs_, n_features_);
    step(held_, fit_, true);
  }
  linearize(held_, fit_, ssr_, n_obs_, n_features_);
  return DynamicInitStatus::kOk;
}

DynamicInitStatus Alignment::result(DynamicInitResult& out) const {
  out.frames = static_cast<int>(K_);
  out.features = n_features_;
  out.observations = n_obs_;
  out.gravity_norm_error = std::abs(g_free_.norm() - kGravity) / kGravity;
  out.residual_rms_px = n_obs_ > 0 ? fx_ * std::sqrt(ssr_ / n_obs_) : 0.0;
  if (!held_.allFinite() || n_features_ < cfg_.dynamic_min_features ||
      !(out.gravity_norm_error <= cfg_.dynamic_max_gravity_error) ||
      !(out.residual_rms_px <= cfg_.dynamic_max_residual_px))
    return DynamicInitStatus::kInconsistent;
  // The state at the last frame, in a world whose z is up and whose yaw is that of B0.
  const Vec3 v0 = held_.head<3>();
  const Mat3 R_W_B0 = Quat::FromTwoVectors(-g0_.normalized(), Vec3::UnitZ()).toRotationMatrix();
  const double tn = ns_to_s(tN_ - t0_);
  ImuState st;
  st.t_ns = tN_;
  st.q_W_B = Quat(R_W_B0 * pre_.back().R).normalized();
  st.p_W_B = R_W_B0 * (v0 * tn + 0.5 * g0_ * tn * tn + pre_.back().alpha);
  st.v_W_B = R_W_B0 * (v0 + g0_ * tn + pre_.back().beta);
  out.state = st;
  out.t_start_ns = t0_;
  out.v_start_W = R_W_B0 * v0;
  // Sigmas from the fit's covariance (pixel variance from its residuals): roll/pitch from
  // gravity's spread across its direction, the velocity carried to the last frame.
  const int dof = std::max(1, fit_.rows - 6);
  const double var = ssr_ / dof;
  const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(fit_free_.H);
  if (!lu.isInvertible()) return DynamicInitStatus::kInconsistent;
  const Eigen::Matrix<double, 6, 6> cov = var * lu.inverse();
  if (!cov.allFinite()) return DynamicInitStatus::kInconsistent;
  const Vec3 gh = g0_.normalized();
  const Mat3 Pperp = Mat3::Identity() - gh * gh.transpose();
  const Mat3 cov_g = Pperp * cov.bottomRightCorner<3, 3>() * Pperp;
  Eigen::Matrix<double, 3, 6> Jv;
  Jv << Mat3::Identity(), tn * Mat3::Identity();
  const Mat3 cov_v = Jv * cov * Jv.transpose();
  InitSigmas sig = cfg_.init_sigma;
  sig.rollpitch = std::max(std::sqrt(std::max(0.0, cov_g.trace()) / 2.0) / kGravity,
                           cfg_.dynamic_min_sigma_rollpitch);
  sig.vel = std::max(std::sqrt(std::max(0.0, cov_v.trace()) / 3.0), cfg_.dynamic_min_sigma_vel);
  out.P = initial_covariance(sig);
  return DynamicInitStatus::kOk;
}

}  // namespace

DynamicInitStatus dynamic_initialize(const std::deque<InitFrame>& window,
                                     const std::deque<ImuSample>& imu, const Rig& rig,
                                     const InitOptions& cfg, const ImuCalib& calib,
                                     DynamicInitResult& out) {
  Alignment a(window, rig, cfg);
  constexpr DynamicInitStatus kOk = DynamicInitStatus::kOk;
  DynamicInitStatus st = a.check_window();
  if (st == kOk) st = a.collect_imu(imu, calib);
  if (st == kOk) st = (a.select_features(), a.linear_fit());
  if (st == kOk) st = a.refine();
  return st == kOk ? a.result(out) : st;
}

}  // namespace vifault::vio
