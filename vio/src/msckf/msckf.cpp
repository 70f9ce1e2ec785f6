#include "vifault/vio/msckf.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <utility>
#include <vector>

#include "dynamic_init.hpp"
#include "fault_monitor.hpp"
#include "feature_model.hpp"
#include "init.hpp"
#include "initializer.hpp"
#include "loss_monitor.hpp"
#include "propagator.hpp"
#include "state_ops.hpp"
#include "track_database.hpp"
#include "updater_msckf.hpp"
#include "updater_slam.hpp"
#include "vifault/core/config_keys.hpp"

namespace vifault::vio {

namespace {

const MsckfConfig& validated(const MsckfConfig& cfg) {
  throw_if_invalid(cfg.validate(), "the filter", "msckf config");
  return cfg;
}

}  // namespace

Msckf::Msckf(const MsckfConfig& cfg, const CameraCalib& cam0, const CameraCalib& cam1,
             const ImuCalib& imu)
    : cfg_(validated(cfg)),
      imu_calib_(imu),
      rig_(std::make_unique<Rig>(cam0, cam1)),
      propagator_(std::make_unique<ImuPropagator>(cfg, imu.noise)),
      tracks_(std::make_unique<TrackDatabase>()),
      slam_updater_(std::make_unique<UpdaterSlam>(cfg, *rig_)),
      msckf_updater_(std::make_unique<UpdaterMsckf>(cfg, *rig_)),
      monitor_(std::make_unique<FaultMonitor>(cfg.resilience, imu, cfg.imu_noise_scale)),
      initializer_(std::make_unique<Initializer>(init_options(cfg), *rig_, imu)),
      loss_(std::make_unique<LossMonitor>(loss_options(cfg))),
      estimate_td_(cfg.estimate_time_offset) {
  reset_state(s_, ImuState(), initial_covariance(cfg_.init_sigma));
  set_time_offset(s_, cfg_.time_offset_s,
                  estimate_td_ ? cfg_.time_offset_sigma_s * cfg_.time_offset_sigma_s : 0.0);
}

Msckf::~Msckf() = default;
Msckf::Msckf(Msckf&&) noexcept = default;
Msckf& Msckf::operator=(Msckf&&) noexcept = default;

void Msckf::initialize(const ImuState& x0) {
  initialize(x0, initial_covariance(cfg_.given_init_sigma));
}

void Msckf::initialize(const ImuState& x0, const Mat15& P0) {
  loss_->reset(x0.t_ns);
  recovering_ = false;
  reset_state(s_, x0, P0);
  tracks_->clear();
  initializer_->clear();
  initialized_ = true;
}

bool Msckf::add_imu(const ImuSample& s) {
  if (!propagator_->acceptable(s, pending_flags_)) return false;
  double gain = 1.0;
  const auto use = monitor_->on_imu(s, gain);
  ImuSample x = s;
  if (cfg_.resilience.mitigation && use != FaultMonitor::SampleUse::kKeep) {
    pending_flags_ |= kFlagImuSuspect;
    if (use == FaultMonitor::SampleUse::kDrop) return false;
    x.omega_B /= gain;  // a gain episode: the sample divided by the gain
    x.a_B /= gain;
  }
  return propagator_->add(x, initialized_ ? std::optional<TimeNs>(s_.imu.t_ns) : std::nullopt,
                          pending_flags_);
}

bool Msckf::try_initialize(const FrameObservations& f, FrameHealth& h) {
  const std::optional<InitStart> start =
      initializer_->try_start(f, propagator_->samples(), first_frame_t_ns_,
                              recovering_ ? &lost_state_ : nullptr, cfg_.resilience.mitigation);
  if (!start) {
    h.flags |= kFlagWaitingForRest;
    return false;
  }
  const bool was_lost = recovering_;
  initialize(start->x, start->P);
  h.flags |= start->flags;
  if (start->from_rest) monitor_->set_initial_gyro_drift(start->gyro_drift);
  if (was_lost) {
    // Carry on from the lost pose: its position and yaw (the new state's own are arbitrary),
    // plus the motion since: the alignment's displacement over its window and, before the
    // window, its start velocity times the time from the loss to the window.
    const ImuState& lost = lost_state_;
    const Quat qr = lost.q_W_B * s_.imu.q_W_B.conjugate();
    const double dyaw = 2.0 * std::atan2(qr.z(), qr.w());  // twist of qr about world z
    const Quat dq(Eigen::AngleAxisd(dyaw, Vec3::UnitZ()));
    ImuState x = s_.imu;
    x.q_W_B = (dq * x.q_W_B).normalized();
    x.v_W_B = dq * x.v_W_B;
    x.p_W_B = lost.p_W_B + dq * (x.p_W_B + start->gap_W);
    const Mat15 P = s_.P.topLeftCorner<kNavDim, kNavDim>();
    reset_state(s_, x, P);
    h.flags |= kFlagReinitialized;
  }
  return true;
}

void Msckf::check_lost(FrameHealth& h) {
  if (!loss_->inconsistent(h, s_.imu.v_W_B.norm())) return;
  lost_state_ = s_.imu;
  recovering_ = true;
  initialized_ = false;
  tracks_->clear();
  initializer_->clear();
}

bool Msckf::update_with_frame(const FrameObservations& f, FrameHealth& h) {
  // Valid observations of this frame.
  std::vector<std::pair<std::uint64_t, TrackObs>> valid;
  valid.reserve(f.obs.size());
  for (const FeatureObservation& o : f.obs) {
    Vec2 m;
    if ((o.cam != 0 && o.cam != 1) || !o.uv.allFinite() ||
        !rig_->cam[o.cam].model.unproject(o.uv, m) || !m.allFinite()) {
      h.flags |= kFlagObsNonFinite;
      continue;
    }
    valid.push_back({o.id, TrackObs{f.t_ns, o.cam, o.uv, m}});
  }
  if (valid.empty()) return false;

  // How the clone moves with the time offset: [R w; v] at the state time, zero unless the
  // motion makes the offset observable (at rest any error of the propagation, a bias drifting
  // from the start, would be read as a large offset). The monitors' evidence uses it always;
  // the covariance (J_td) only while the offset is estimated and the IMU is not suspect (a
  // faulty IMU's errors would be read as one).
  Eigen::Matrix<double, 6, 1> J_td = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> td_dir = Eigen::Matrix<double, 6, 1>::Zero();
  if (!propagator_->samples().empty()) {
    const Vec3 w = propagator_->samples().front().omega_B - s_.imu.bg;
    if (w.norm() >= cfg_.time_offset_min_rate_rad_s ||
        s_.imu.v_W_B.norm() >= cfg_.time_offset_min_speed_m_s) {
      td_dir.head<3>() = s_.imu.q_W_B * w;
      td_dir.tail<3>() = s_.imu.v_W_B;
    }
  }
  if (estimate_td_ && !td_dir.isZero(0.0)) {
    const auto& v = monitor_->verdicts();
    const bool imu_ok = !detected(v[static_cast<int>(Stream::kGyro)]) &&
                        !detected(v[static_cast<int>(Stream::kAccel)]) &&
                        !(h.flags & (kFlagImuGap | kFlagImuSuspect | kFlagNoImu));
    // Frame stamps that jitter, or a right camera not of the left one's time, are no constant
    // offset either.
    bool stamps_ok = true;
    for (int c = 0; c < 2; ++c)
      stamps_ok = stamps_ok && !(detected(v[static_cast<std::size_t>(c)]) &&
                                 (v[static_cast<std::size_t>(c)].kind == FaultKind::kCameraJitter ||
                                  v[static_cast<std::size_t>(c)].kind == FaultKind::kCameraDesync));
    if (imu_ok && stamps_ok) J_td = td_dir;
  }
  augment_clone(s_, f.t_ns, J_td);
  s_.clones.back().td_dir = td_dir;
  // One observation per (id, camera): a landmark's go to the SLAM update, the rest extend the
  // tracks.
  std::vector<std::vector<SlamObs>> slam_obs(s_.landmarks.size());
  for (const auto& [id, o] : valid) {
    const int li = s_.landmark_index(id);
    if (li >= 0) {
      auto& v = slam_obs[static_cast<std::size_t>(li)];
      if (v.empty() || v.back().cam < o.cam) v.push_back({o.cam, o.uv});
      continue;
    }
    tracks_->add(id, o);
  }
  // Landmarks not seen in this frame leave the state (marginalized).
  for (int j = s_.n_landmarks() - 1; j >= 0; --j) {
    if (!slam_obs[static_cast<std::size_t>(j)].empty()) continue;
    remove_landmark(s_, j);
    slam_obs.erase(slam_obs.begin() + j);
  }
  slam_updater_->update(s_, slam_obs, h);

  // MSCKF candidates: the tracks that ended, and those that reach the clone about to leave.
  const bool marg = static_cast<int>(s_.clones.size()) > cfg_.max_clones;
  const TimeNs t_old = s_.clones.front().t_ns;
  std::vector<std::uint64_t> candidates;
  for (const auto& [id, v] : tracks_->tracks()) {
    if (v.back().t_ns != f.t_ns || (marg && v.front().t_ns == t_old)) candidates.push_back(id);
  }
  h.n_candidates = static_cast<int>(candidates.size());
  msckf_updater_->update(s_, *tracks_, candidates, f.t_ns, h);
  for (auto id : candidates) tracks_->erase(id);
  if (marg) {
    marginalize_clone(s_, 0);
    tracks_->remove_time(t_old);
  }
  return true;
}

void Msckf::guard(FrameHealth& h) {
  if (restore_if_not_finite(s_, before_)) h.flags |= kFlagUpdateReverted;
  // The time offset stays within its bound (a correction beyond it is not believed).
  if (estimate_td_ && !(std::abs(s_.td_s - cfg_.time_offset_s) <= cfg_.max_time_offset_s))
    s_.td_s = std::clamp(std::isfinite(s_.td_s) ? s_.td_s : cfg_.time_offset_s,
                         cfg_.time_offset_s - cfg_.max_time_offset_s,
                         cfg_.time_offset_s + cfg_.max_time_offset_s);
  if (condition_covariance(s_.P)) h.flags |= kFlagCovarianceFixed;
  const double ps = std::sqrt(std::max(0.0, s_.P.block<3, 3>(kErrPos, kErrPos).trace()));
  h.pos_sigma_m = ps;
  if (!(ps <= cfg_.max_position_sigma_m)) h.flags |= kFlagDiverged;
}

void Msckf::set_pixel_sigma(double rotation_rad, double dt_s) {
  // Jittered stamps: the image moves over the stamp error by the rotation rate times the focal
  // length and by the speed over the depth of the near features (a room seen from a head).
  constexpr double kTypicalDepthM = 1.0;
  double sigma = cfg_.sigma_px;
  const double st = monitor_->camera_time_sigma_s();
  if (st > 0.0 && dt_s > 0.0) {
    const double f = rig_->cam[0].model.intrinsics()[0];
    const double px_per_s = f * (rotation_rad / dt_s + s_.imu.v_W_B.norm() / kTypicalDepthM);
    sigma = std::hypot(cfg_.sigma_px, px_per_s * st);
  }
  slam_updater_->set_pixel_sigma(sigma);
  msckf_updater_->set_pixel_sigma(sigma);
}

FrameResult Msckf::make_result(const FrameHealth& h) const {
  FrameResult r;
  r.t_ns = h.t_ns;
  r.initialized = initialized_;
  r.state = s_.imu;
  r.P_diag = s_.P.diagonal().head<kNavDim>();
  r.P_pose = s_.P.topLeftCorner<6, 6>();
  r.health = h;
  r.health.verdicts = monitor_->verdicts();
  r.health.td_s = s_.td_s;
  r.health.td_sigma_s = std::sqrt(std::max(0.0, s_.P(kTimeOffsetIndex, kTimeOffsetIndex)));
  r.health.n_tracks = static_cast<int>(tracks_->size());
  return r;
}

FrameResult Msckf::process_frame(const FrameObservations& f, const FrontendStats* images) {
  const auto t_start = std::chrono::steady_clock::now();
  FrameHealth h;
  h.t_ns = f.t_ns;
  h.index = f.index;
  h.flags = pending_flags_;
  pending_flags_ = 0;
  h.n_obs = static_cast<int>(f.obs.size());
  if ((have_frame_ && f.t_ns <= last_frame_t_ns_) ||
      (initialized_ && f.t_ns + s_to_ns(s_.td_s) < s_.imu.t_ns)) {
    h.flags |= kFlagFrameOutOfOrder;
    h.mode = Mode::kRejected;
    return make_result(h);
  }
  const double dt_s = have_frame_ ? ns_to_s(f.t_ns - last_frame_t_ns_) : 0.0;
  if (!have_frame_) first_frame_t_ns_ = f.t_ns;
  have_frame_ = true;
  last_frame_t_ns_ = f.t_ns;
  monitor_->begin_frame(f.t_ns);
  const bool mitigate = cfg_.resilience.mitigation;
  if (mitigate)
    propagator_->set_noise_inflation(monitor_->gyro_noise_inflation(),
                                     monitor_->accel_noise_inflation());
  if (!initialized_ && !try_initialize(f, h)) {
    h.mode = recovering_ ? Mode::kReinitializing : Mode::kUninitialized;
    FrameEvidence e{f};
    e.dt_s = dt_s;
    e.images = images;
    monitor_->end_frame(e);
    return make_result(h);
  }
  save_state(s_, before_);
  const Mat3 R_prev = s_.imu.q_W_B.toRotationMatrix();
  propagator_->propagate(s_, f.t_ns + s_to_ns(s_.td_s), h);
  monitor_->frame_propagated();
  h.mode = (h.flags & kFlagImuGap) ? Mode::kImuFallback : Mode::kImuOnly;
  const Mat3 R_prop = s_.imu.q_W_B.toRotationMatrix();
  const Vec3 v_prop = s_.imu.v_W_B;
  if (mitigate) set_pixel_sigma(so3_log(R_prev.transpose() * R_prop).norm(), dt_s);
  const double P_theta = s_.P.block<3, 3>(kErrTheta, kErrTheta).trace(), P_v = s_.P.block<3, 3>(kErrVel, kErrVel).trace();
  if (update_with_frame(f, h) && h.mode == Mode::kImuOnly) h.mode = Mode::kVisualInertial;
  guard(h);
  h.n_slam = s_.n_landmarks();
  check_lost(h);
  // The monitors see the updates' corrections and how far the rotation moved the view.
  const Mat3 R_upd = s_.imu.q_W_B.toRotationMatrix();
  const Vec3 dtheta_B = so3_log(R_prop.transpose() * R_upd);
  const Vec3 dv_B = R_upd.transpose() * (s_.imu.v_W_B - v_prop);
  const double expected_px =
      so3_log(R_prev.transpose() * R_prop).norm() * rig_->cam[0].model.intrinsics()[0];
  const bool clean_imu = !(h.flags & (kFlagImuGap | kFlagImuSuspect | kFlagNoImu));
  const UpdaterMsckf::OffsetScore& sc = msckf_updater_->offset_score();
  monitor_->set_offset_score(sc.g, sc.information);
  if (estimate_td_)
    monitor_->set_time_offset(s_.td_s - cfg_.time_offset_s,
                              std::sqrt(std::max(0.0, s_.P(kTimeOffsetIndex, kTimeOffsetIndex))));
  FrameEvidence e{f};
  e.initialized = true;
  e.dtheta_B = dtheta_B;
  e.dv_B = dv_B;
  e.dt_s = dt_s;
  e.expected_px = expected_px;
  e.clean_imu = clean_imu && h.mode == Mode::kVisualInertial;
  e.dP_theta = P_theta - s_.P.block<3, 3>(kErrTheta, kErrTheta).trace();
  e.dP_v = P_v - s_.P.block<3, 3>(kErrVel, kErrVel).trace();
  e.images = images;
  e.n_used = h.n_used + h.n_slam_used;
  e.n_gated = h.n_gated + h.n_slam_gated;
  monitor_->end_frame(e);
  // Mitigation estimates the time offset once the monitors saw evidence of one (from its
  // configured value and prior on); a clean run keeps the filter as it was.
  if (mitigate && cfg_.resilience.estimate_time_offset && !estimate_td_ &&
      monitor_->time_offset_seen()) {
    estimate_td_ = true;
    set_time_offset(s_, s_.td_s, cfg_.time_offset_sigma_s * cfg_.time_offset_sigma_s);
  }
  if (mitigate)
    inflate_bias(s_, monitor_->gyro_bias_variance(dt_s), monitor_->accel_bias_variance(dt_s),
                 monitor_->orientation_variance());
  FrameResult res = make_result(h);
  res.update_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace vifault::vio
