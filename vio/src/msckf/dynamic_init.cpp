#include "dynamic_init.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Dense>

#include "imu_step.hpp"
#include "init.hpp"

namespace vifault::vio {

InitFrame make_init_frame(const FrameObservations& f, const Rig& rig, const MsckfConfig& cfg) {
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

/// Rotation, gravity-free velocity and position integrals from t_0 (the state R = I, v = 0,
/// p = 0 there) at each of the frame times, with gyro bias bg and no accelerometer bias.
struct Preintegrated {
  Mat3 R = Mat3::Identity();
  Vec3 beta = Vec3::Zero();   ///< integral of R a_m [m/s]
  Vec3 alpha = Vec3::Zero();  ///< double integral of R a_m [m]
};

/// The IMU at time t, linearly interpolated between the samples around it.
ImuSample sample_at(const std::vector<ImuSample>& s, std::size_t i1, TimeNs t) {
  const ImuSample& b = s[i1];
  if (i1 == 0 || b.t_ns == t) return ImuSample{t, b.omega_B, b.a_B};
  const ImuSample& a = s[i1 - 1];
  const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return ImuSample{t, a.omega_B + u * (b.omega_B - a.omega_B), a.a_B + u * (b.a_B - a.a_B)};
}

std::vector<Preintegrated> preintegrate(const std::vector<ImuSample>& s,
                                        const std::vector<TimeNs>& t_frames, const Vec3& bg) {
  std::vector<Preintegrated> out(t_frames.size());
  ImuState x;
  x.bg = bg;
  const TimeNs t0 = t_frames.front();
  // The caller guarantees s.front().t_ns <= t0 and s.back().t_ns >= the last frame time.
  std::size_t i = 0;
  while (s[i].t_ns <= t0 && i + 1 < s.size()) ++i;  // s[i]: the first sample after t0
  ImuSample prev = sample_at(s, i, t0);
  for (std::size_t k = 1; k < t_frames.size(); ++k) {
    const TimeNs tk = t_frames[k];
    while (true) {
      const bool last = s[i].t_ns >= tk || i + 1 == s.size();
      const ImuSample next = last ? sample_at(s, i, tk) : s[i];
      const double dt = ns_to_s(next.t_ns - prev.t_ns);
      if (dt > 0.0) x = imu_step_mean(x, prev.omega_B, next.omega_B, prev.a_B, next.a_B, dt);
      prev = next;
      if (last) break;
      ++i;
    }
    const double t = ns_to_s(tk - t0);
    out[k].R = x.q_W_B.toRotationMatrix();
    out[k].beta = x.v_W_B - gravity_W() * t;
    out[k].alpha = x.p_W_B - 0.5 * gravity_W() * t * t;
  }
  return out;
}

/// The rows of one observation: A (2 x 6, on [v0 g0]) theta + B (2 x 3) P_f = y, times w.
struct ObsRows {
  int frame = 0;
  int cam = 0;
  Vec2 m = Vec2::Zero();
  double w = 1.0;  ///< inverse depth
};

struct Feature {
  std::uint64_t id = 0;
  std::vector<ObsRows> obs;
  double depth0 = 0.0;  ///< first stereo depth seen (first weights)
  Vec3 P = Vec3::Zero();
};

struct Fit {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  int rows = 0;
};

}  // namespace

DynamicInitStatus dynamic_initialize(const std::deque<InitFrame>& window,
                                     const std::deque<ImuSample>& imu, const Rig& rig,
                                     const MsckfConfig& cfg, const ImuCalib& calib,
                                     DynamicInitResult& out) {
  const std::size_t K = window.size();
  if (K < 3 || ns_to_s(window.back().t_ns - window.front().t_ns) < cfg.dynamic_window_s)
    return DynamicInitStatus::kShortWindow;
  const TimeNs t0 = window.front().t_ns, tN = window.back().t_ns;

  // The IMU covers the window without gaps.
  std::vector<ImuSample> s;
  const TimeNs margin = s_to_ns(cfg.imu_gap_max_s);
  for (const ImuSample& x : imu) {
    if (x.t_ns < t0 - margin || x.t_ns > tN + margin) continue;
    if (!s.empty() && x.t_ns - s.back().t_ns > margin) return DynamicInitStatus::kImuIncomplete;
    s.push_back(x);
  }
  if (s.size() < 2 || s.front().t_ns > t0 || s.back().t_ns < tN ||
      static_cast<double>(s.size()) < 0.8 * ns_to_s(tN - t0) * calib.rate_hz)
    return DynamicInitStatus::kImuIncomplete;
  std::vector<TimeNs> t_frames(K);
  for (std::size_t k = 0; k < K; ++k) t_frames[k] = window[k].t_ns;
  const std::vector<Preintegrated> pre = preintegrate(s, t_frames, Vec3::Zero());

  // Features seen in at least three frames, the most observed first.
  std::map<std::uint64_t, Feature> by_id;
  std::map<std::uint64_t, int> frames_seen;
  for (std::size_t k = 0; k < K; ++k)
    for (const InitFrame::Point& p : window[k].points) {
      Feature& f = by_id[p.id];
      f.id = p.id;
      ++frames_seen[p.id];
      if (f.depth0 == 0.0) f.depth0 = p.depth;
      for (int c = 0; c < 2; ++c)
        if (p.seen[c]) f.obs.push_back({static_cast<int>(k), c, p.m[c], 1.0});
    }
  std::vector<Feature> feats;
  for (auto& [id, f] : by_id)
    if (frames_seen[id] >= 3) feats.push_back(std::move(f));
  std::stable_sort(feats.begin(), feats.end(), [](const Feature& a, const Feature& b) {
    return a.obs.size() > b.obs.size();
  });
  if (static_cast<int>(feats.size()) > cfg.dynamic_max_features)
    feats.resize(static_cast<std::size_t>(cfg.dynamic_max_features));
  const double default_depth = 3.0;
  for (Feature& f : feats)
    for (ObsRows& o : f.obs) o.w = 1.0 / (f.depth0 > 0.0 ? f.depth0 : default_depth);

  // Per frame and camera: M = R_CB R_k^T and the constant part of X.
  auto row_terms = [&](const ObsRows& o, Eigen::Matrix<double, 2, 6>& A,
                       Eigen::Matrix<double, 2, 3>& B, Vec2& y) {
    const Pose& T_C_B = rig.T_C_B[o.cam];
    const Mat3 M = T_C_B.R() * pre[static_cast<std::size_t>(o.frame)].R.transpose();
    const double t = ns_to_s(t_frames[static_cast<std::size_t>(o.frame)] - t0);
    Eigen::Matrix<double, 2, 3> r;
    r << 1.0, 0.0, -o.m.x(), 0.0, 1.0, -o.m.y();
    const Eigen::Matrix<double, 2, 3> rM = r * M;
    B = o.w * rM;
    A << -o.w * t * rM, -o.w * 0.5 * t * t * rM;
    y = o.w * (rM * pre[static_cast<std::size_t>(o.frame)].alpha - r * T_C_B.p);
  };
  // Builds the reduced (Schur) system; features whose own block is singular are skipped.
  auto build = [&](Fit& fit, int& n_features) {
    fit = Fit();
    n_features = 0;
    for (Feature& f : feats) {
      if (f.obs.size() < 3) continue;
      Eigen::Matrix<double, 6, 6> HAA = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 3> HAB = Eigen::Matrix<double, 6, 3>::Zero();
      Mat3 HBB = Mat3::Zero();
      Eigen::Matrix<double, 6, 1> bA = Eigen::Matrix<double, 6, 1>::Zero();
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
  };
  // Back-substitutes the features for theta, reweights by the new depths, and returns the
  // squared reprojection errors [normalized^2] (outliers beyond `gate2` removed when > 0).
  auto back_substitute = [&](const Eigen::Matrix<double, 6, 1>& theta, double gate2,
                             double& ssr, int& n_obs) {
    ssr = 0.0;
    n_obs = 0;
    for (Feature& f : feats) {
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
        const double t = ns_to_s(t_frames[k] - t0);
        const Vec3 p_k = t * theta.head<3>() + 0.5 * t * t * theta.tail<3>() + pre[k].alpha;
        const Vec3 X = rig.T_C_B[o.cam] * (pre[k].R.transpose() * (f.P - p_k));
        if (!(X.z() > cfg.min_depth_m)) continue;
        const double e2 = (X.head<2>() / X.z() - o.m).squaredNorm();
        if (gate2 > 0.0 && !(e2 <= gate2)) continue;
        o.w = 1.0 / X.z();
        ssr += e2;
        ++n_obs;
        kept.push_back(o);
      }
      f.obs = std::move(kept);
    }
  };

  const double fx = rig.cam[0].model.intrinsics()[0];
  const double gate2 = std::pow(cfg.dynamic_outlier_px / fx, 2);
  Fit fit;
  int n_features = 0, n_obs = 0;
  double ssr = 0.0;
  Eigen::Matrix<double, 6, 1> theta = Eigen::Matrix<double, 6, 1>::Zero();
  for (int round = 0; round < 3; ++round) {
    build(fit, n_features);
    if (n_features < cfg.dynamic_min_features) return DynamicInitStatus::kFewFeatures;
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(fit.H);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12))
      return DynamicInitStatus::kInconsistent;  // v0, g0 not determined by this window
    theta = ldlt.solve(fit.g);
    if (!theta.allFinite()) return DynamicInitStatus::kInconsistent;
    back_substitute(theta, round == 0 ? 0.0 : gate2, ssr, n_obs);
    if (round == 0) back_substitute(theta, gate2, ssr, n_obs);  // first weights were guesses
  }
  // Gauss-Newton on the reprojection errors from the linear solution: the linear rows carry
  // the measured coordinates in their design matrix, which biases the scale low (5-8 % at
  // walking speed on simulated tracks). Features are eliminated per feature as above.
  struct Block {
    Eigen::Matrix<double, 6, 3> HAB;
    Mat3 HBBi;
    Vec3 bB;
    bool used = false;
  };
  std::vector<Block> blocks(feats.size());
  auto linearize = [&](const Eigen::Matrix<double, 6, 1>& th, Fit& f_out, double& ssr_out,
                       int& n_out, int& nf_out) {
    f_out = Fit();
    ssr_out = 0.0;
    n_out = 0;
    nf_out = 0;
    for (std::size_t i = 0; i < feats.size(); ++i) {
      Feature& f = feats[i];
      Block& bl = blocks[i];
      bl.used = false;
      if (f.obs.size() < 3) continue;
      Eigen::Matrix<double, 6, 6> HAA = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 3> HAB = Eigen::Matrix<double, 6, 3>::Zero();
      Mat3 HBB = Mat3::Zero();
      Eigen::Matrix<double, 6, 1> bA = Eigen::Matrix<double, 6, 1>::Zero();
      Vec3 bB = Vec3::Zero();
      int n_f = 0;
      double ssr_f = 0.0;
      for (const ObsRows& o : f.obs) {
        const std::size_t k = static_cast<std::size_t>(o.frame);
        const double t = ns_to_s(t_frames[k] - t0);
        const Vec3 p_k = t * th.head<3>() + 0.5 * t * t * th.tail<3>() + pre[k].alpha;
        const Pose& T_C_B = rig.T_C_B[o.cam];
        const Mat3 M = T_C_B.R() * pre[k].R.transpose();
        const Vec3 X = M * (f.P - p_k) + T_C_B.p;
        if (!(X.z() > cfg.min_depth_m)) continue;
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
  };
  auto step = [&](Eigen::Matrix<double, 6, 1>& th, const Fit& f, bool hold_g) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    if (hold_g)
      d.head<3>() = f.H.topLeftCorner<3, 3>().ldlt().solve(f.g.head<3>());
    else
      d = f.H.ldlt().solve(f.g);
    th += d;
    for (std::size_t i = 0; i < feats.size(); ++i)
      if (blocks[i].used)
        feats[i].P += blocks[i].HBBi * (blocks[i].bB - blocks[i].HAB.transpose() * d);
  };
  for (int it = 0; it < 5; ++it) {
    linearize(theta, fit, ssr, n_obs, n_features);
    if (n_features < cfg.dynamic_min_features) return DynamicInitStatus::kFewFeatures;
    step(theta, fit, false);
  }
  linearize(theta, fit, ssr, n_obs, n_features);
  const Fit fit_free = fit;  // its information gives the covariance
  const Vec3 g_free = theta.tail<3>();
  // Gravity held at |g|, then the velocity and the features refined with it.
  const Vec3 g0 = kGravity * g_free.normalized();
  Eigen::Matrix<double, 6, 1> held = theta;
  held.tail<3>() = g0;
  for (int it = 0; it < 3; ++it) {
    linearize(held, fit, ssr, n_obs, n_features);
    step(held, fit, true);
  }
  linearize(held, fit, ssr, n_obs, n_features);
  out.frames = static_cast<int>(K);
  out.features = n_features;
  out.observations = n_obs;
  out.gravity_norm_error = std::abs(g_free.norm() - kGravity) / kGravity;
  out.residual_rms_px = n_obs > 0 ? fx * std::sqrt(ssr / n_obs) : 0.0;
  if (!held.allFinite() || n_features < cfg.dynamic_min_features ||
      !(out.gravity_norm_error <= cfg.dynamic_max_gravity_error) ||
      !(out.residual_rms_px <= cfg.dynamic_max_residual_px))
    return DynamicInitStatus::kInconsistent;

  // The state at the last frame, in a world whose z is up and whose yaw is that of B0.
  const Vec3 v0 = held.head<3>();
  const Mat3 R_W_B0 = Quat::FromTwoVectors(-g0.normalized(), Vec3::UnitZ()).toRotationMatrix();
  const double tn = ns_to_s(tN - t0);
  ImuState st;
  st.t_ns = tN;
  st.q_W_B = Quat(R_W_B0 * pre.back().R).normalized();
  st.p_W_B = R_W_B0 * (v0 * tn + 0.5 * g0 * tn * tn + pre.back().alpha);
  st.v_W_B = R_W_B0 * (v0 + g0 * tn + pre.back().beta);
  out.state = st;
  out.t_start_ns = t0;
  out.v_start_W = R_W_B0 * v0;
  // Sigmas from the fit's covariance (pixel variance from its residuals): roll/pitch from
  // gravity's spread across its direction, the velocity carried to the last frame.
  const int dof = std::max(1, fit.rows - 6);
  const double var = ssr / dof;
  const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(fit_free.H);
  if (!lu.isInvertible()) return DynamicInitStatus::kInconsistent;
  const Eigen::Matrix<double, 6, 6> cov = var * lu.inverse();
  if (!cov.allFinite()) return DynamicInitStatus::kInconsistent;
  const Vec3 gh = g0.normalized();
  const Mat3 Pperp = Mat3::Identity() - gh * gh.transpose();
  const Mat3 cov_g = Pperp * cov.bottomRightCorner<3, 3>() * Pperp;
  Eigen::Matrix<double, 3, 6> Jv;
  Jv << Mat3::Identity(), tn * Mat3::Identity();
  const Mat3 cov_v = Jv * cov * Jv.transpose();
  InitSigmas sig = cfg.init_sigma;
  sig.rollpitch =
      std::max(std::sqrt(std::max(0.0, cov_g.trace()) / 2.0) / kGravity,
               cfg.dynamic_min_sigma_rollpitch);
  sig.vel = std::max(std::sqrt(std::max(0.0, cov_v.trace()) / 3.0), cfg.dynamic_min_sigma_vel);
  out.P = initial_covariance(sig);
  return DynamicInitStatus::kOk;
}

}  // namespace vifault::vio
