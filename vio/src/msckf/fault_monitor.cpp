#include "fault_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace vifault::vio {

namespace {

constexpr int kGyro = static_cast<int>(Stream::kGyro);
constexpr int kAccel = static_cast<int>(Stream::kAccel);

/// p = 0.5 where value reaches alarm, rising linearly from 0 at `base`, capped at 1.
double ramp(double value, double base, double alarm) {
  if (!(value > base) || !(alarm > base)) return 0.0;
  return std::min(1.0, 0.5 * (value - base) / (alarm - base));
}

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
  } else {
    // The second differences need evenly spaced accepted samples.
    gyro_.ok.clear();
    accel_.ok.clear();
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
  double p_g = gyro_rate_err_.norm() >= cfg_.gyro_bias_floor ? ramp(z_g, 1.0, cfg_.bias_alarm_z) : 0.0;
  const double p_a =
      accel_err_.norm() >= cfg_.accel_bias_floor ? ramp(z_a, 1.0, cfg_.bias_alarm_z) : 0.0;
  if (init_drift_.norm() > 0.0) p_g = 1.0;  // drift seen at rest: known from the start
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
    p_g = std::max(p_g, gate_p_);
  }
  set(kGyro, p_g, FaultKind::kImuBiasDrift, inst);
  set(kAccel, p_a, FaultKind::kImuBiasDrift, inst);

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
        if (std::max({pn, pb, po}) >= 0.5) {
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
    if (frame_dt_.size() >= 10) {
      std::vector<double> d(frame_dt_.begin(), frame_dt_.end());
      const double med = median_of(d);
      int off = 0;
      // Spacings of 1.5 periods and more are frames missing from the sequence, not jitter.
      for (const double x : frame_dt_)
        if (std::abs(x - med) > cfg_.frame_time_tolerance_s && x < 1.5 * med) ++off;
      const double frac = static_cast<double>(off) / frame_dt_.size();
      const double p = ramp(frac, 0.0, cfg_.jitter_alarm_fraction + 0.2);
      set(0, p, FaultKind::kCameraJitter, inst);
      set(1, p, FaultKind::kCameraJitter, inst);
    }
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
  camera_suspect_ = v_[0].p >= 0.5 || v_[1].p >= 0.5;
  last_frame_t_ = f.t_ns;
  have_frame_ = true;
}

double FaultMonitor::gyro_bias_variance(double dt_s) const {
  // Only once detected (p >= 0.5): a clean run's corrections leave the filter as it is.
  const double p = v_[kGyro].kind == FaultKind::kImuBiasDrift && v_[kGyro].p >= 0.5 ? v_[kGyro].p : 0.0;
  // While a camera is suspect, the visual corrections that measured the rate are suspect too
  // (a jittered or late camera looks like a moving bias): only a drift seen at rest counts.
  const double rate =
      camera_suspect_ ? init_drift_.norm() : std::max(gyro_rate_err_.norm(), init_drift_.norm());
  const double s = cfg_.bias_inflation_gain * rate * p;
  const double gs = gate_p_ >= 0.5 && !camera_suspect_ ? cfg_.gate_inflation_sigma * gate_p_ : 0.0;
  return s * s * dt_s + gs * gs;
}

double FaultMonitor::orientation_variance() const {
  if (gate_p_ < 0.5 || camera_suspect_) return 0.0;
  const double s = cfg_.gate_inflation_sigma * gate_p_;
  return s * s;
}

double FaultMonitor::accel_bias_variance(double dt_s) const {
  if (camera_suspect_) return 0.0;  // as for the gyro
  const double p = v_[kAccel].kind == FaultKind::kImuBiasDrift && v_[kAccel].p >= 0.5 ? v_[kAccel].p : 0.0;
  const double s = cfg_.bias_inflation_gain * accel_err_.norm() * p;
  return s * s * dt_s;
}

}  // namespace vifault::vio
