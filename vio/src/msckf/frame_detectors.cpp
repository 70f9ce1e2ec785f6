#include "frame_detectors.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>

namespace vifault::vio {

namespace {

// Fixed parts of the detectors' rules (the thresholds a user tunes are ResilienceConfig's).
constexpr int kMinGateCount = 10;         ///< gate verdict from this many judged features on
constexpr double kGateBaseFraction = 0.1; ///< gated share where the gate verdict starts to rise
constexpr double kMinObsLevel = 10.0;     ///< running observation count to judge drops from
constexpr double kObsKeep = 0.9, kObsGain = 0.1;  ///< running observation count per frame
constexpr double kImageKeep = 0.95, kImageGain = 0.05;  ///< running mean / sharpness per frame
constexpr double kExposureJump = 0.5;     ///< relative change of the mean intensity: exposure
constexpr int kMinStereoJudged = 10;      ///< stereo matches judged to read a desync from
constexpr std::size_t kSpacings = 20;     ///< frame spacings kept [frames]
constexpr std::size_t kMinSpacings = 10;  ///< the share of irregular spacings is among at least
constexpr double kMissingFrameSpacing = 1.5;  ///< spacing [median spacings] of a missing frame
constexpr double kJitterFractionSpan = 0.2;   ///< from the alarm share to p = 1
constexpr double kOffsetSigmas = 3.0;     ///< estimate off its configured value by this many sigma

}  // namespace

double ramp(double value, double base, double alarm) {
  if (!(value > base) || !(alarm > base)) return 0.0;
  return std::min(1.0, 0.5 * (value - base) / (alarm - base));
}

bool is_bias(FaultKind k) { return k == FaultKind::kImuBiasDrift || k == FaultKind::kImuBiasStep; }

double median_of(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

void raise_verdict(Verdicts& inst, int stream, double p, FaultKind kind) {
  if (p > inst[static_cast<std::size_t>(stream)].p)
    inst[static_cast<std::size_t>(stream)] = StreamVerdict{p, kind};
}

void UpdateEvidenceDetector::judge(const FrameInput& in, Verdicts& inst) {
  const FrameEvidence& e = in.e;
  // Bias: the updates' corrections over the window (frames propagated on clean IMU only).
  double z_g = 0.0, z_a = 0.0;
  if (in.warm && e.clean_imu && e.dt_s > 0.0) {
    corr_.push_back({e.dtheta_B, e.dv_B, e.dt_s, std::max(0.0, e.dP_theta), std::max(0.0, e.dP_v)});
    double T = 0.0;
    for (const auto& c : corr_) T += c.dt;
    while (corr_.size() > 1 && T - corr_.front().dt >= cfg_.bias_window_s) {
      T -= corr_.front().dt;
      corr_.pop_front();
    }
  }
  if (!corr_.empty()) {
    double T = 0.0, pth = 0.0, pv = 0.0;
    Vec3 sth = Vec3::Zero(), sdv = Vec3::Zero();
    for (const auto& c : corr_) {
      T += c.dt;
      sth += c.dtheta;
      sdv += c.dv;
      pth += c.dP_theta;
      pv += c.dP_v;
    }
    if (T >= 0.5 * cfg_.bias_window_s) {
      gyro_rate_err_ = sth / T;
      accel_err_ = sdv / T;
      z_g = pth > 0.0 ? sth.squaredNorm() / pth : 0.0;
      z_a = pv > 0.0 ? sdv.squaredNorm() / pv : 0.0;
    }
  }
  const double p_g =
      gyro_rate_err_.norm() >= cfg_.gyro_bias_floor ? ramp(z_g, 1.0, cfg_.bias_alarm_z) : 0.0;
  const double p_a =
      accel_err_.norm() >= cfg_.accel_bias_floor ? ramp(z_a, 1.0, cfg_.bias_alarm_z) : 0.0;
  // A drift seen at rest is known from the start.
  if (init_drift_.norm() > 0.0) raise_verdict(inst, kGyroStream, 1.0, FaultKind::kImuBiasDrift);
  // Consistency: the gates' verdict on the propagation.
  gate_p_ = 0.0;
  if (e.initialized) {
    gates_.push_back({std::max(0, e.n_used), std::max(0, e.n_gated)});
    if (static_cast<int>(gates_.size()) > cfg_.gate_window) gates_.pop_front();
    int u = 0, g = 0;
    for (const auto& [a, b] : gates_) {
      u += a;
      g += b;
    }
    if (u + g >= kMinGateCount)
      gate_p_ = ramp(static_cast<double>(g) / (u + g), kGateBaseFraction, cfg_.gate_alarm_fraction);
    raise_verdict(inst, kGyroStream, gate_p_, in.gyro_bias_kind);
  }
  // The corrections name a bias change; a step in the samples before says which.
  raise_verdict(inst, kGyroStream, p_g, in.gyro_bias_kind);
  raise_verdict(inst, kAccelStream, p_a, in.accel_bias_kind);
}

bool CameraStreamDetector::judge_images(const FrontendStats& images, std::size_t c,
                                        Verdicts& inst) {
  const int stream = static_cast<int>(c);
  const int ic = stream;
  bool suspect = false;
  if (images.frozen[ic]) {
    raise_verdict(inst, stream, 1.0, FaultKind::kCameraFreeze);
    suspect = true;
  } else if (!images.missing[ic] && (images.black[ic] || images.blank[ic])) {
    raise_verdict(inst, stream, 1.0, FaultKind::kCameraExposure);
    suspect = true;
  } else if (!images.missing[ic] && mean_level_[c] > 0.0 &&
             images.smooth_cells[ic] < cfg_.smooth_cells_alarm) {
    // (A covering changes the mean too; its smooth cells name it below.)
    const double rel = std::abs(images.mean_intensity[ic] - mean_level_[c]) / mean_level_[c];
    if (rel > kExposureJump) {
      raise_verdict(inst, stream, 1.0, FaultKind::kCameraExposure);
      suspect = true;
    }
  }
  // Pixel noise from the image's own noise estimate (an absolute level: a noisy camera is
  // noisy from its first frame); blur from the edges' sharpness against its running level.
  if (!suspect && !images.missing[ic]) {
    const double pn =
        ramp(images.noise_dn[ic], 0.5 * cfg_.image_noise_alarm_dn, cfg_.image_noise_alarm_dn);
    double pb = 0.0;
    if (sharp_level_[c] > 0.0) {
      const double loss = 1.0 - images.sharpness[ic] / sharp_level_[c];
      pb = ramp(loss, 0.5 * (1.0 - cfg_.blur_alarm_ratio), 1.0 - cfg_.blur_alarm_ratio);
    }
    // Smooth cells without pixel noise: a covering or a smear on part of the lens.
    const double po = ramp(images.smooth_cells[ic], 0.0, cfg_.smooth_cells_alarm);
    raise_verdict(inst, stream, pn, FaultKind::kCameraNoise);
    raise_verdict(inst, stream, pb, FaultKind::kCameraBlur);
    raise_verdict(inst, stream, po, FaultKind::kCameraOcclusion);
    if (std::max({pn, pb, po}) >= kDetectedP) {
      suspect = true;
    } else if (images.sharpness[ic] > 0.0) {
      sharp_level_[c] = sharp_level_[c] > 0.0
                            ? kImageKeep * sharp_level_[c] + kImageGain * images.sharpness[ic]
                            : images.sharpness[ic];
    }
  }
  // Stereo matches the epipolar and depth checks reject: the right image is not of the left
  // one's time (clean runs: at most 5 % rejected per frame).
  const int judged = images.stereo_matched + images.stereo_rejected;
  if (c == 1 && !suspect && judged >= kMinStereoJudged &&
      images.stereo_rejected > cfg_.desync_rejected_fraction * judged) {
    raise_verdict(inst, stream, 1.0, FaultKind::kCameraDesync);
    suspect = true;
  }
  if (!suspect && !images.missing[ic])
    mean_level_[c] = mean_level_[c] > 0.0
                         ? kImageKeep * mean_level_[c] + kImageGain * images.mean_intensity[ic]
                         : images.mean_intensity[ic];
  return suspect;
}

void CameraStreamDetector::judge(const FrameInput& in, Verdicts& inst) {
  const FrameEvidence& e = in.e;
  // Observation counts against their running level, and motion of the tracks.
  std::array<int, 2> n{0, 0};
  std::array<std::vector<double>, 2> moved;
  std::array<std::unordered_map<std::uint64_t, Vec2>, 2> uv;
  for (const auto& o : e.f.obs) {
    if (o.cam != 0 && o.cam != 1) continue;
    const auto c = static_cast<std::size_t>(o.cam);
    ++n[c];
    uv[c][o.id] = o.uv;
    const auto it = prev_uv_[c].find(o.id);
    if (it != prev_uv_[c].end()) moved[c].push_back((o.uv - it->second).norm());
  }
  for (std::size_t c = 0; c < 2; ++c) {
    const int stream = static_cast<int>(c);
    const double level = obs_level_[c];
    // The frontend's image health names what the observations alone cannot.
    bool suspect = e.images != nullptr && judge_images(*e.images, c, inst);
    // A camera without observations: a drop once it lasts two frames; a single missing frame
    // is a random drop, named when the camera is back (one frame later either way).
    const bool dropped = !suspect && level >= kMinObsLevel && n[c] == 0;
    if (dropped) {
      if (++drop_run_[c] >= 2) raise_verdict(inst, stream, 1.0, FaultKind::kCameraDrop);
      suspect = true;
    } else {
      if (drop_run_[c] == 1) raise_verdict(inst, stream, 1.0, FaultKind::kCameraRandomDrop);
      drop_run_[c] = 0;
    }
    if (!suspect && level >= kMinObsLevel && n[c] < cfg_.min_obs_fraction * level) {
      raise_verdict(inst, stream, 1.0, FaultKind::kCameraOcclusion);
      suspect = true;
    }
    // Without images (simulated tracks) a freeze shows as tracks that did not move while the
    // filter's rotation moved the view.
    if (!e.images && moved[c].size() >= 5 && e.expected_px > cfg_.freeze_min_motion_px &&
        median_of(moved[c]) < cfg_.freeze_max_motion_px) {
      raise_verdict(inst, stream, 1.0, FaultKind::kCameraFreeze);
      suspect = true;
    }
    if (!suspect) obs_level_[c] = level > 0.0 ? kObsKeep * level + kObsGain * n[c] : n[c];
    if (n[c] > 0) prev_uv_[c] = std::move(uv[c]);
  }
}

void FrameTimingDetector::judge(const FrameInput& in, Verdicts& inst) {
  const TimeNs t_ns = in.e.f.t_ns;
  if (!in.have_previous || t_ns <= in.previous_t_ns) return;
  frame_dt_.push_back(ns_to_s(t_ns - in.previous_t_ns));
  if (frame_dt_.size() > kSpacings) frame_dt_.pop_front();
  // Judged from the third spacing: the share of irregular spacings among at least ten, and
  // their median deviation from the median spacing (jitter on every frame is named within a
  // few frames; one late frame, such as a time offset's onset, moves neither much).
  if (frame_dt_.size() < 3) return;
  std::vector<double> d(frame_dt_.begin(), frame_dt_.end());
  const double med = median_of(d);
  int off = 0;
  std::vector<double> dev;
  // Spacings of 1.5 periods and more are frames missing from the sequence, not jitter.
  for (const double x : frame_dt_) {
    if (x >= kMissingFrameSpacing * med) continue;
    dev.push_back(std::abs(x - med));
    if (dev.back() > cfg_.frame_time_tolerance_s) ++off;
  }
  const double frac = static_cast<double>(off) /
                      static_cast<double>(std::max(frame_dt_.size(), kMinSpacings));
  const double mad = dev.size() >= 3 ? median_of(dev) : 0.0;
  jitter_sigma_s_ = mad / (0.6745 * std::sqrt(2.0));
  const double p =
      std::max(ramp(frac, 0.0, cfg_.jitter_alarm_fraction + kJitterFractionSpan),
               ramp(mad, 0.5 * cfg_.frame_time_tolerance_s, cfg_.frame_time_tolerance_s));
  raise_verdict(inst, 0, p, FaultKind::kCameraJitter);
  raise_verdict(inst, 1, p, FaultKind::kCameraJitter);
}

void TimeOffsetDetector::judge(const FrameInput& in, Verdicts& inst) {
  const FrameEvidence& e = in.e;
  // The score test of the updates along the offset. A consistent filter's scores sum to zero
  // within their information's square root; frames td off the IMU's time leave a residual the
  // clones' offset directions explain. Judged on frames propagated on clean IMU samples,
  // time_offset_hold_s after any other verdict; a verdict forgets what was gathered (a faulty
  // stream's errors are not an offset's).
  bool quiet = e.clean_imu;
  for (const Verdicts* vs : std::initializer_list<const Verdicts*>{&inst, &in.fused})
    for (const StreamVerdict& x : *vs)
      quiet = quiet && (!detected(x) || x.kind == FaultKind::kCameraTimeOffset);
  if (!quiet || !have_quiet_) {
    quiet_since_ = e.f.t_ns;
    have_quiet_ = true;
    sum_g_ = sum_info_ = 0.0;
  }
  if (quiet && in.warm && e.dt_s > 0.0 && score_info_ > 0.0 &&
      ns_to_s(e.f.t_ns - quiet_since_) >= cfg_.time_offset_hold_s) {
    const double keep = std::exp(-e.dt_s / cfg_.time_offset_window_s);
    sum_g_ = keep * sum_g_ + score_g_;
    sum_info_ = keep * sum_info_ + score_info_;
    const double z = sum_g_ / std::sqrt(sum_info_);
    const double p = ramp(std::abs(z), 0.5 * cfg_.time_offset_alarm_z, cfg_.time_offset_alarm_z);
    raise_verdict(inst, 0, p, FaultKind::kCameraTimeOffset);
    raise_verdict(inst, 1, p, FaultKind::kCameraTimeOffset);
    if (p >= kDetectedP) td_seen_ = true;
  }
  score_g_ = score_info_ = 0.0;
  // The filter's estimate: the cameras' frames are not of the time their stamps say, once the
  // estimate is off its configured value by more than three sigma.
  if (td_sigma_s_ > 0.0 && std::abs(dtd_s_) > kOffsetSigmas * td_sigma_s_) {
    const double p =
        ramp(std::abs(dtd_s_), 0.5 * cfg_.time_offset_alarm_s, cfg_.time_offset_alarm_s);
    raise_verdict(inst, 0, p, FaultKind::kCameraTimeOffset);
    raise_verdict(inst, 1, p, FaultKind::kCameraTimeOffset);
  }
}

}  // namespace vifault::vio
