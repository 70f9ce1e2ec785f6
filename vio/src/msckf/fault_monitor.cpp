#include "fault_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/QR>

namespace vifault::vio {

namespace {

constexpr int kGyro = static_cast<int>(Stream::kGyro);
constexpr int kAccel = static_cast<int>(Stream::kAccel);

/// p = 0.5 where value reaches alarm, rising linearly from 0 at `base`, capped at 1.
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

}  // namespace

FaultMonitor::FaultMonitor(const ResilienceConfig& cfg, const ImuCalib& imu,
                           double imu_noise_scale)
    : cfg_(cfg), period_s_(1.0 / imu.rate_hz) {
  const double r = std::sqrt(imu.rate_hz);
  gyro_.sigma = std::max(imu.noise.gyro_noise_density * imu_noise_scale * r, 1e-6);
  accel_.sigma = std::max(imu.noise.accel_noise_density * imu_noise_scale * r, 1e-5);
  noise_n_ = static_cast<std::size_t>(std::max(8.0, std::round(cfg.noise_window_s * imu.rate_hz)));
  // Step: x = a + b t + c t^2 + s H(t) over the window (t centred, H = 1 on its second half);
  // s is the weights' dot product with the samples, with std sigma |w| for white noise.
  step_block_ = std::max(1, static_cast<int>(std::floor(imu.rate_hz / 200.0 + 1e-9)));
  step_sigma_scale_ = step_block_ == 1 ? 1.0 : 1.0 / std::sqrt(static_cast<double>(step_block_));
  const double step_rate_hz = imu.rate_hz / step_block_;
  const int n = 2 * std::max(2, static_cast<int>(std::round(cfg.step_half_window_s * step_rate_hz)));
  Eigen::MatrixXd A(n, 4);
  for (int i = 0; i < n; ++i) {
    const double t = (i - 0.5 * (n - 1)) / n;
    A.row(i) << 1.0, t, t * t, i >= n / 2 ? 1.0 : 0.0;
  }
  const Eigen::MatrixXd pinv = (A.transpose() * A).ldlt().solve(A.transpose());
  step_w_ = pinv.row(3).transpose();
  step_w_norm_ = step_w_.norm();
  // An orthonormal basis of the model: the fit's residual is |x|^2 - |Q^T x|^2.
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  step_q_ = qr.householderQ() * Eigen::MatrixXd::Identity(n, 4);
}

void FaultMonitor::reset_step(Sensor& s) {
  s.recent.clear();
  s.block_sum.setZero();
  s.block_n = 0;
}

void FaultMonitor::push_step(Sensor& s, const Vec3& sample, TimeNs t_ns) {
  Vec3 x = sample;
  if (step_block_ > 1) {
    s.block_sum += sample;
    if (++s.block_n < step_block_) return;
    x = s.block_sum / static_cast<double>(step_block_);
    s.block_sum.setZero();
    s.block_n = 0;
  }
  const auto n = static_cast<std::size_t>(step_w_.size());
  s.recent.push_back(x);
  if (s.recent.size() > n) s.recent.pop_front();
  if (s.recent.size() < n) return;
  // Per axis the step against its noise std: the model's white noise or, where the motion is
  // not a quadratic over the window (a fast turn), the fit's residual std if larger.
  Eigen::Matrix<double, Eigen::Dynamic, 3> X(static_cast<Eigen::Index>(n), 3);
  for (std::size_t i = 0; i < n; ++i) X.row(static_cast<Eigen::Index>(i)) = s.recent[i].transpose();
  const Vec3 step = X.transpose() * step_w_;
  const Eigen::Matrix<double, 4, 3> c = step_q_.transpose() * X;
  const double dof = static_cast<double>(n) - 4.0;
  double z = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double res2 = std::max(0.0, X.col(k).squaredNorm() - c.col(k).squaredNorm()) / dof;
    z = std::max(z, std::abs(step[k]) /
                        (std::max(std::sqrt(res2), s.sigma * step_sigma_scale_) * step_w_norm_));
  }
  // The window slides over a step for several samples: keep the best fit of this one.
  if (z >= cfg_.step_alarm_z &&
      (!s.have_step || ns_to_s(t_ns - s.step_t_ns) > 2.0 * cfg_.step_half_window_s || z > s.step_z)) {
    s.step_t_ns = t_ns;
    s.step_z = z;
    s.step_size = step;
    s.have_step = true;
    s.step_new = true;
  }
}

FaultKind FaultMonitor::bias_kind(const Sensor& s, TimeNs t_ns) const {
  return s.step_episode || (s.have_step && ns_to_s(t_ns - s.step_t_ns) <= cfg_.step_memory_s)
             ? FaultKind::kImuBiasStep
             : FaultKind::kImuBiasDrift;
}

void FaultMonitor::push_noise(Sensor& s, const Vec3& x) {
  s.ok.push_back(x);
  if (s.ok.size() > 3) s.ok.pop_front();
  if (s.ok.size() < 3) return;
  const double d2 = (s.ok[2] - 2.0 * s.ok[1] + s.ok[0]).squaredNorm() / 3.0;
  s.d2.push_back(d2);
  s.d2_sum += d2;
  if (s.d2.size() > noise_n_) {
    s.d2_sum -= s.d2.front();
    s.d2.pop_front();
  }
}

void FaultMonitor::judge_sensor(Sensor& s, const Vec3& x, bool implausible, double spike_thr,
                                double clip_min, bool& drop) {
  // Frozen: the same vector as the previous sample (noise makes that impossible for a live
  // sensor); clipped: one axis repeating a large magnitude exactly.
  bool frozen = false, clipped = false;
  if (s.have_raw) {
    frozen = x == s.last_raw;
    if (!frozen)
      for (int i = 0; i < 3; ++i)
        clipped = clipped || (std::abs(x[i]) >= clip_min && std::abs(x[i]) == std::abs(s.last_raw[i]));
  }
  s.frozen_run = frozen ? s.frozen_run + 1 : 0;
  s.last_raw = x;
  s.have_raw = true;
  if (frozen) ++s.n_frozen;
  if (clipped) ++s.n_clipped;
  if (implausible) ++s.n_implausible;
  // Spike: far from the last accepted sample (left out); three in a row is a new level. It
  // counts as a spike once the signal comes back after one or two such samples (a step or a
  // gain onset does not).
  bool spike = false;
  if (s.have_ok && !implausible && (x - s.last_ok).cwiseAbs().maxCoeff() > spike_thr) {
    if (++s.jumps < 3) spike = true;
  } else if (!implausible) {
    if (s.jumps > 0 && s.jumps < 3) ++s.n_spike;
    s.jumps = 0;
  }
  if (implausible || spike || frozen || clipped) {
    drop = true;
    return;
  }
  s.last_ok = x;
  s.have_ok = true;
  s.jumps = 0;
}

FaultMonitor::SampleUse FaultMonitor::on_imu(const ImuSample& smp, double& gain) {
  if (have_t_) {
    const double dt = ns_to_s(smp.t_ns - last_t_);
    max_spacing_s_ = std::max(max_spacing_s_, dt);
    if (dt > 1.5 * period_s_) {  // the step fit needs evenly spaced samples
      reset_step(gyro_);
      reset_step(accel_);
    }
    if (std::abs(dt - period_s_) > cfg_.timestamp_tolerance * period_s_) ++n_irregular_;
  }
  last_t_ = smp.t_ns;
  have_t_ = true;
  ++n_samples_;
  const double r = smp.a_B.norm() / kGravity;
  const bool bad_a = std::abs(smp.a_B.norm() - kGravity) > cfg_.max_dynamic_accel;
  implausible_run_ = bad_a ? implausible_run_ + 1 : 0;
  if (!gain_active_ && implausible_run_ >= 2 && r > 1.0) {
    gain_active_ = true;
    gain_sum_ = gain_n_ = 0;
    gain_normal_run_ = 0;
    gyro_.jumps = accel_.jumps = 0;  // the onset's jumps were no spikes
  }
  if (gain_active_) {
    // Which explains the sample better: gain 1 or the episode's gain? Only samples above g
    // count as scaled, so the gain stays above 1 and a rescaled sample is never larger than
    // the raw one that passed the range checks.
    const double g_est = gain_n_ > 0 ? gain_sum_ / gain_n_ : r;
    if (r <= 1.0 || std::abs(r - 1.0) < std::abs(r / g_est - 1.0)) {
      if (++gain_normal_run_ >= 10) gain_active_ = false;
    } else {
      gain_normal_run_ = 0;
      gain_sum_ += r;
      ++gain_n_;
      gain = gain_sum_ / gain_n_;
      ++n_gain_;
      gain_in_frame_ = true;
      reset_step(gyro_);  // (the step fit sees raw samples only)
      reset_step(accel_);
      return SampleUse::kRescale;
    }
  }
  const bool bad_w = smp.omega_B.norm() > cfg_.max_gyro_rate;
  bool drop_w = false, drop_a = false;
  judge_sensor(gyro_, smp.omega_B, bad_w, cfg_.spike_gyro, cfg_.clip_min_gyro, drop_w);
  judge_sensor(accel_, smp.a_B, bad_a, cfg_.spike_accel, cfg_.clip_min_accel, drop_a);
  const bool keep = !drop_w && !drop_a;
  if (keep) {
    push_noise(gyro_, smp.omega_B);
    push_noise(accel_, smp.a_B);
    push_step(gyro_, smp.omega_B, smp.t_ns);
    push_step(accel_, smp.a_B, smp.t_ns);
  } else {
    // The second differences and the step fit need evenly spaced accepted samples.
    gyro_.ok.clear();
    accel_.ok.clear();
    reset_step(gyro_);
    reset_step(accel_);
  }
  return keep ? SampleUse::kKeep : SampleUse::kDrop;
}

void FaultMonitor::set(int stream, double p, FaultKind kind, Verdicts& inst) const {
  if (p > inst[static_cast<std::size_t>(stream)].p)
    inst[static_cast<std::size_t>(stream)] = StreamVerdict{p, kind};
}

void FaultMonitor::begin_frame(TimeNs t_ns) {
  Verdicts inst{};
  // Time stamps: the interval since the previous frame, including its end.
  double spacing = max_spacing_s_;
  if (have_t_ && have_frame_) spacing = std::max(spacing, ns_to_s(t_ns - last_t_));
  if (have_frame_ && !have_t_) spacing = ns_to_s(t_ns - last_frame_t_);
  if (spacing > cfg_.gap_periods * period_s_) {
    set(kGyro, 1.0, FaultKind::kImuDropout, inst);
    set(kAccel, 1.0, FaultKind::kImuDropout, inst);
  }
  if (n_samples_ > 1) {
    const double frac = static_cast<double>(n_irregular_) / (n_samples_ - 1);
    const double p = ramp(frac, 0.0, cfg_.jitter_alarm_fraction);
    set(kGyro, p, FaultKind::kImuJitter, inst);
    set(kAccel, p, FaultKind::kImuJitter, inst);
  }
  if (n_gain_ > 0) {
    set(kGyro, 1.0, FaultKind::kImuScale, inst);
    set(kAccel, 1.0, FaultKind::kImuScale, inst);
  }
  n_gain_ = 0;
  for (int k : {kGyro, kAccel}) {
    Sensor& s = k == kGyro ? gyro_ : accel_;
    const double n = std::max(1, n_samples_);
    if (s.n_frozen >= 2 || s.frozen_run >= 2) set(k, 1.0, FaultKind::kImuFreeze, inst);
    if (s.n_clipped > 0) set(k, 1.0, FaultKind::kImuSaturation, inst);
    // One implausible sample alone opens nothing (a spike is confirmed by its return, a gain
    // fault by the episode).
    if (s.n_implausible > 0)
      set(k, s.n_implausible >= 2 ? 1.0 : 0.45,
          s.n_implausible >= 2 ? FaultKind::kImuScale : FaultKind::kImuSpike, inst);
    if (s.n_spike > 0) set(k, std::min(1.0, 0.5 + s.n_spike / n), FaultKind::kImuSpike, inst);
    s.noise_ratio = s.d2.size() >= noise_n_ / 2
                        ? std::sqrt(s.d2_sum / s.d2.size() / (6.0 * s.sigma * s.sigma))
                        : 1.0;
    set(k, ramp(s.noise_ratio, 1.0, cfg_.noise_alarm_ratio), FaultKind::kImuNoise, inst);
    // A step in the samples (p = 0.5 at step_alarm_z; clean head motion stays below 7.3).
    if (s.step_new)
      set(k, ramp(s.step_z, 0.5 * cfg_.step_alarm_z, cfg_.step_alarm_z), FaultKind::kImuBiasStep, inst);
    s.step_new = false;
    s.n_frozen = s.n_clipped = s.n_implausible = s.n_spike = 0;
  }
  n_samples_ = n_irregular_ = 0;
  max_spacing_s_ = 0.0;
  imu_inst_ = inst;
}

void FaultMonitor::frame_propagated() {
  gain_in_frame_ = gain_active_;
}

// A rescaled sample keeps the gain's error, a few per cent of the signal and systematic over the
// episode: densities of about 0.4 m/s^2/sqrt(Hz) and 0.03 rad/s/sqrt(Hz) (x200) cover it.
constexpr double kGainInflation = 200.0;
// The measured noise ratio counts once it is halfway to the alarm (p >= 0.25): the ratio of a
// clean window scatters by about 20 % around 1.
double FaultMonitor::gyro_noise_inflation() const {
  const double r = gyro_.noise_ratio >= 0.5 * (1.0 + cfg_.noise_alarm_ratio) ? gyro_.noise_ratio : 1.0;
  return std::max(gain_in_frame_ ? kGainInflation : 1.0, r);
}
double FaultMonitor::accel_noise_inflation() const {
  const double r = accel_.noise_ratio >= 0.5 * (1.0 + cfg_.noise_alarm_ratio) ? accel_.noise_ratio : 1.0;
  return std::max(gain_in_frame_ ? kGainInflation : 1.0, r);
}

void FaultMonitor::end_frame(const FrameObservations& f, bool initialized, const Vec3& dtheta_B,
                             const Vec3& dv_B, double dt_s, double expected_px, bool clean_imu,
                             double dP_theta, double dP_v, const FrontendStats* images,
                             int n_used, int n_gated) {
  Verdicts inst = imu_inst_;
  // Bias: the updates' corrections over the window (frames propagated on clean IMU only).
  if (initialized && !have_init_t_) {
    init_t_ = f.t_ns;
    have_init_t_ = true;
  }
  const bool warm = initialized && ns_to_s(f.t_ns - init_t_) >= cfg_.bias_warmup_s;
  double z_g = 0.0, z_a = 0.0;
  if (warm && clean_imu && dt_s > 0.0) {
    corr_.push_back({dtheta_B, dv_B, dt_s, std::max(0.0, dP_theta), std::max(0.0, dP_v)});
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
  if (init_drift_.norm() > 0.0) set(kGyro, 1.0, FaultKind::kImuBiasDrift, inst);
  // Consistency: the gates' verdict on the propagation.
  gate_p_ = 0.0;
  if (initialized) {
    gates_.push_back({std::max(0, n_used), std::max(0, n_gated)});
    if (static_cast<int>(gates_.size()) > cfg_.gate_window) gates_.pop_front();
    int u = 0, g = 0;
    for (const auto& [a, b] : gates_) {
      u += a;
      g += b;
    }
    if (u + g >= 10) gate_p_ = ramp(static_cast<double>(g) / (u + g), 0.1, cfg_.gate_alarm_fraction);
    set(kGyro, gate_p_, bias_kind(gyro_, f.t_ns), inst);
  }
  // The corrections name a bias change; a step in the samples before says which.
  set(kGyro, p_g, bias_kind(gyro_, f.t_ns), inst);
  set(kAccel, p_a, bias_kind(accel_, f.t_ns), inst);

  // Cameras: observation counts against their running level, and motion of the tracks.
  std::array<int, 2> n{0, 0};
  std::array<std::vector<double>, 2> moved;
  std::array<std::unordered_map<std::uint64_t, Vec2>, 2> uv;
  for (const auto& o : f.obs) {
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
    bool suspect = false;
    // The frontend's image health names what the observations alone cannot.
    if (images) {
      const int ic = static_cast<int>(c);
      if (images->frozen[ic]) {
        set(stream, 1.0, FaultKind::kCameraFreeze, inst);
        suspect = true;
      } else if (!images->missing[ic] && (images->black[ic] || images->blank[ic])) {
        set(stream, 1.0, FaultKind::kCameraExposure, inst);
        suspect = true;
      } else if (!images->missing[ic] && mean_level_[c] > 0.0 &&
                 images->smooth_cells[ic] < cfg_.smooth_cells_alarm) {
        // (A covering changes the mean too; its smooth cells name it below.)
        const double rel = std::abs(images->mean_intensity[ic] - mean_level_[c]) / mean_level_[c];
        if (rel > 0.5) {
          set(stream, 1.0, FaultKind::kCameraExposure, inst);
          suspect = true;
        }
      }
      // Pixel noise from the image's own noise estimate (an absolute level: a noisy camera is
      // noisy from its first frame); blur from the edges' sharpness against its running level.
      if (!suspect && !images->missing[ic]) {
        const double pn = ramp(images->noise_dn[ic], 0.5 * cfg_.image_noise_alarm_dn,
                               cfg_.image_noise_alarm_dn);
        double pb = 0.0;
        if (sharp_level_[c] > 0.0) {
          const double loss = 1.0 - images->sharpness[ic] / sharp_level_[c];
          pb = ramp(loss, 0.5 * (1.0 - cfg_.blur_alarm_ratio), 1.0 - cfg_.blur_alarm_ratio);
        }
        // Smooth cells without pixel noise: a covering or a smear on part of the lens.
        const double po = ramp(images->smooth_cells[ic], 0.0, cfg_.smooth_cells_alarm);
        set(stream, pn, FaultKind::kCameraNoise, inst);
        set(stream, pb, FaultKind::kCameraBlur, inst);
        set(stream, po, FaultKind::kCameraOcclusion, inst);
        if (std::max({pn, pb, po}) >= kDetectedP) {
          suspect = true;
        } else if (images->sharpness[ic] > 0.0) {
          sharp_level_[c] = sharp_level_[c] > 0.0
                                ? 0.95 * sharp_level_[c] + 0.05 * images->sharpness[ic]
                                : images->sharpness[ic];
        }
      }
      // Stereo matches the epipolar and depth checks reject: the right image is not of the
      // left one's time (clean runs: at most 5 % rejected per frame).
      const int judged = images->stereo_matched + images->stereo_rejected;
      if (c == 1 && !suspect && judged >= 10 &&
          images->stereo_rejected > cfg_.desync_rejected_fraction * judged) {
        set(stream, 1.0, FaultKind::kCameraDesync, inst);
        suspect = true;
      }
      if (!suspect && !images->missing[ic])
        mean_level_[c] = mean_level_[c] > 0.0
                             ? 0.95 * mean_level_[c] + 0.05 * images->mean_intensity[ic]
                             : images->mean_intensity[ic];
    }
    // A camera without observations: a drop once it lasts two frames; a single missing frame
    // is a random drop, named when the camera is back (one frame later either way).
    const bool dropped = !suspect && level >= 10.0 && n[c] == 0;
    if (dropped) {
      if (++drop_run_[c] >= 2) set(stream, 1.0, FaultKind::kCameraDrop, inst);
      suspect = true;
    } else {
      if (drop_run_[c] == 1) set(stream, 1.0, FaultKind::kCameraRandomDrop, inst);
      drop_run_[c] = 0;
    }
    if (!suspect && level >= 10.0 && n[c] < cfg_.min_obs_fraction * level) {
      set(stream, 1.0, FaultKind::kCameraOcclusion, inst);
      suspect = true;
    }
    // Without images (simulated tracks) a freeze shows as tracks that did not move while the
    // filter's rotation moved the view.
    if (!images && moved[c].size() >= 5 && expected_px > cfg_.freeze_min_motion_px &&
        median_of(moved[c]) < cfg_.freeze_max_motion_px) {
      set(stream, 1.0, FaultKind::kCameraFreeze, inst);
      suspect = true;
    }
    if (!suspect) obs_level_[c] = level > 0.0 ? 0.9 * level + 0.1 * n[c] : n[c];
    if (n[c] > 0) prev_uv_[c] = std::move(uv[c]);
  }

  // Camera time stamps: spacings against their recent median.
  if (have_frame_ && f.t_ns > last_frame_t_) {
    frame_dt_.push_back(ns_to_s(f.t_ns - last_frame_t_));
    if (frame_dt_.size() > 20) frame_dt_.pop_front();
    // Judged from the third spacing: the share of irregular spacings among at least ten, and
    // their median deviation from the median spacing (jitter on every frame is named within a
    // few frames; one late frame, such as a time offset's onset, moves neither much).
    if (frame_dt_.size() >= 3) {
      std::vector<double> d(frame_dt_.begin(), frame_dt_.end());
      const double med = median_of(d);
      int off = 0;
      std::vector<double> dev;
      // Spacings of 1.5 periods and more are frames missing from the sequence, not jitter.
      for (const double x : frame_dt_) {
        if (x >= 1.5 * med) continue;
        dev.push_back(std::abs(x - med));
        if (dev.back() > cfg_.frame_time_tolerance_s) ++off;
      }
      const double frac =
          static_cast<double>(off) / static_cast<double>(std::max<std::size_t>(frame_dt_.size(), 10));
      const double mad = dev.size() >= 3 ? median_of(dev) : 0.0;
      const double p = std::max(ramp(frac, 0.0, cfg_.jitter_alarm_fraction + 0.2),
                                ramp(mad, 0.5 * cfg_.frame_time_tolerance_s, cfg_.frame_time_tolerance_s));
      set(0, p, FaultKind::kCameraJitter, inst);
      set(1, p, FaultKind::kCameraJitter, inst);
    }
  }

  // Time-offset evidence: the score test of the updates along the offset. A consistent
  // filter's scores sum to zero within their information's square root; frames td off the
  // IMU's time leave a residual the clones' offset directions explain. Judged on frames
  // propagated on clean IMU samples, time_offset_hold_s after any other verdict; a verdict
  // forgets what was gathered (a faulty stream's errors are not an offset's).
  {
    bool quiet = clean_imu;
    for (const Verdicts* vs : {&inst, &v_})
      for (const StreamVerdict& x : *vs)
        quiet = quiet && (!detected(x) || x.kind == FaultKind::kCameraTimeOffset);
    if (!quiet || !have_quiet_) {
      quiet_since_ = f.t_ns;
      have_quiet_ = true;
      sum_g_ = sum_info_ = 0.0;
    }
    if (quiet && warm && dt_s > 0.0 && score_info_ > 0.0 &&
        ns_to_s(f.t_ns - quiet_since_) >= cfg_.time_offset_hold_s) {
      const double keep = std::exp(-dt_s / cfg_.time_offset_window_s);
      sum_g_ = keep * sum_g_ + score_g_;
      sum_info_ = keep * sum_info_ + score_info_;
      const double z = sum_g_ / std::sqrt(sum_info_);
      const double p = ramp(std::abs(z), 0.5 * cfg_.time_offset_alarm_z, cfg_.time_offset_alarm_z);
      set(0, p, FaultKind::kCameraTimeOffset, inst);
      set(1, p, FaultKind::kCameraTimeOffset, inst);
      if (p >= kDetectedP) td_seen_ = true;
    }
    score_g_ = score_info_ = 0.0;
  }

  // Time offset (estimated by the filter): the cameras' frames are not of the time their stamps
  // say, once the estimate is off its configured value by more than three sigma.
  if (td_sigma_s_ > 0.0 && std::abs(dtd_s_) > 3.0 * td_sigma_s_) {
    const double p = ramp(std::abs(dtd_s_), 0.5 * cfg_.time_offset_alarm_s, cfg_.time_offset_alarm_s);
    set(0, p, FaultKind::kCameraTimeOffset, inst);
    set(1, p, FaultKind::kCameraTimeOffset, inst);
  }

  // Smoothing: a verdict decays unless renewed; the kind follows the stronger evidence.
  for (std::size_t k = 0; k < v_.size(); ++k) {
    const double kept = cfg_.decay * v_[k].p;
    if (inst[k].p >= kept) {
      v_[k] = inst[k];
    } else {
      v_[k].p = kept;
    }
    if (v_[k].p < 1e-3) v_[k] = StreamVerdict{};
  }
  camera_suspect_ = detected(v_[0]) || detected(v_[1]);
  // A bias alarm named a step: the step's size is the bias change; its variance is added once
  // (mitigation), and the alarm keeps the name until it closes.
  for (int k : {kGyro, kAccel}) {
    Sensor& s = k == kGyro ? gyro_ : accel_;
    const StreamVerdict& v = v_[static_cast<std::size_t>(k)];
    s.step_var = 0.0;
    if (detected(v) && v.kind == FaultKind::kImuBiasStep) {
      if (!s.step_episode) s.step_var = s.step_size.cwiseAbs2().maxCoeff();
      s.step_episode = true;
    } else if (!detected(v) && s.step_episode) {
      s.step_episode = false;
      s.have_step = false;
    }
  }
  last_frame_t_ = f.t_ns;
  have_frame_ = true;
}

double FaultMonitor::gyro_bias_variance(double dt_s) const {
  // Only once detected: a clean run's corrections leave the filter as it is.
  const double p = is_bias(v_[kGyro].kind) && detected(v_[kGyro]) ? v_[kGyro].p : 0.0;
  // While a camera is suspect, the visual corrections that measured the rate are suspect too
  // (a jittered or late camera looks like a moving bias): only a drift seen at rest counts.
  const double rate =
      camera_suspect_ ? init_drift_.norm() : std::max(gyro_rate_err_.norm(), init_drift_.norm());
  const double s = cfg_.bias_inflation_gain * rate * p;
  const double gs = gate_p_ >= kDetectedP && !camera_suspect_ ? cfg_.gate_inflation_sigma * gate_p_ : 0.0;
  return s * s * dt_s + gs * gs + gyro_.step_var;
}

double FaultMonitor::orientation_variance() const {
  if (gate_p_ < kDetectedP || camera_suspect_) return 0.0;
  const double s = cfg_.gate_inflation_sigma * gate_p_;
  return s * s;
}

double FaultMonitor::accel_bias_variance(double dt_s) const {
  if (camera_suspect_) return accel_.step_var;  // as for the gyro (a step is seen in the samples)
  const double p = is_bias(v_[kAccel].kind) && detected(v_[kAccel]) ? v_[kAccel].p : 0.0;
  const double s = cfg_.bias_inflation_gain * accel_err_.norm() * p;
  return s * s * dt_s + accel_.step_var;
}

}  // namespace vifault::vio
