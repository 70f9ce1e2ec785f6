#include "fault_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <vector>

#include <Eigen/QR>

namespace vifault::vio {

namespace {

constexpr int kGyro = kGyroStream;
constexpr int kAccel = kAccelStream;

}  // namespace

FaultMonitor::FaultMonitor(const ResilienceConfig& cfg, const ImuCalib& imu,
                           double imu_noise_scale)
    : cfg_(cfg), period_s_(1.0 / imu.rate_hz), updates_(cfg), cameras_(cfg), timing_(cfg),
      time_offset_(cfg) {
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

void FaultMonitor::begin_frame(TimeNs t_ns) {
  Verdicts inst{};
  // Time stamps: the interval since the previous frame, including its end.
  double spacing = max_spacing_s_;
  if (have_t_ && have_frame_) spacing = std::max(spacing, ns_to_s(t_ns - last_t_));
  if (have_frame_ && !have_t_) spacing = ns_to_s(t_ns - last_frame_t_);
  if (spacing > cfg_.gap_periods * period_s_) {
    raise_verdict(inst, kGyro, 1.0, FaultKind::kImuDropout);
    raise_verdict(inst, kAccel, 1.0, FaultKind::kImuDropout);
  }
  if (n_samples_ > 1) {
    const double frac = static_cast<double>(n_irregular_) / (n_samples_ - 1);
    const double p = ramp(frac, 0.0, cfg_.jitter_alarm_fraction);
    raise_verdict(inst, kGyro, p, FaultKind::kImuJitter);
    raise_verdict(inst, kAccel, p, FaultKind::kImuJitter);
  }
  if (n_gain_ > 0) {
    raise_verdict(inst, kGyro, 1.0, FaultKind::kImuScale);
    raise_verdict(inst, kAccel, 1.0, FaultKind::kImuScale);
  }
  n_gain_ = 0;
  for (int k : {kGyro, kAccel}) {
    Sensor& s = k == kGyro ? gyro_ : accel_;
    const double n = std::max(1, n_samples_);
    if (s.n_frozen >= 2 || s.frozen_run >= 2) raise_verdict(inst, k, 1.0, FaultKind::kImuFreeze);
    if (s.n_clipped > 0) raise_verdict(inst, k, 1.0, FaultKind::kImuSaturation);
    // One implausible sample alone opens nothing (a spike is confirmed by its return, a gain
    // fault by the episode).
    if (s.n_implausible > 0)
      raise_verdict(inst, k, s.n_implausible >= 2 ? 1.0 : 0.45,
          s.n_implausible >= 2 ? FaultKind::kImuScale : FaultKind::kImuSpike);
    if (s.n_spike > 0) raise_verdict(inst, k, std::min(1.0, 0.5 + s.n_spike / n), FaultKind::kImuSpike);
    s.noise_ratio = s.d2.size() >= noise_n_ / 2
                        ? std::sqrt(s.d2_sum / s.d2.size() / (6.0 * s.sigma * s.sigma))
                        : 1.0;
    raise_verdict(inst, k, ramp(s.noise_ratio, 1.0, cfg_.noise_alarm_ratio), FaultKind::kImuNoise);
    // A step in the samples (p = 0.5 at step_alarm_z; clean head motion stays below 7.3).
    if (s.step_new)
      raise_verdict(inst, k, ramp(s.step_z, 0.5 * cfg_.step_alarm_z, cfg_.step_alarm_z), FaultKind::kImuBiasStep);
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

void FaultMonitor::end_frame(const FrameEvidence& e) {
  if (e.initialized && !have_init_t_) {
    init_t_ = e.f.t_ns;
    have_init_t_ = true;
  }
  const FrameInput in{e,
                      e.initialized && ns_to_s(e.f.t_ns - init_t_) >= cfg_.bias_warmup_s,
                      bias_kind(gyro_, e.f.t_ns),
                      bias_kind(accel_, e.f.t_ns),
                      have_frame_,
                      last_frame_t_,
                      v_};
  Verdicts inst = imu_inst_;
  for (FrameDetector* d : std::initializer_list<FrameDetector*>{&updates_, &cameras_, &timing_,
                                                                 &time_offset_})
    d->judge(in, inst);
  fuse(inst);
  last_frame_t_ = e.f.t_ns;
  have_frame_ = true;
}

void FaultMonitor::fuse(const Verdicts& inst) {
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
}

double FaultMonitor::gyro_bias_variance(double dt_s) const {
  // Only once detected: a clean run's corrections leave the filter as it is.
  const double p = is_bias(v_[kGyro].kind) && detected(v_[kGyro]) ? v_[kGyro].p : 0.0;
  // While a camera is suspect, the visual corrections that measured the rate are suspect too
  // (a jittered or late camera looks like a moving bias): only a drift seen at rest counts.
  const double rate =
      camera_suspect_ ? updates_.initial_gyro_drift().norm()
                      : std::max(updates_.gyro_rate_error().norm(), updates_.initial_gyro_drift().norm());
  const double s = cfg_.bias_inflation_gain * rate * p;
  const double gate_p = updates_.gate_p();
  const double gs =
      gate_p >= kDetectedP && !camera_suspect_ ? cfg_.gate_inflation_sigma * gate_p : 0.0;
  return s * s * dt_s + gs * gs + gyro_.step_var;
}

double FaultMonitor::camera_time_sigma_s() const {
  for (int c = 0; c < 2; ++c) {
    const StreamVerdict& v = v_[static_cast<std::size_t>(c)];
    if (detected(v) && v.kind == FaultKind::kCameraJitter) return timing_.jitter_sigma_s();
  }
  return 0.0;
}

double FaultMonitor::orientation_variance() const {
  const double gate_p = updates_.gate_p();
  if (gate_p < kDetectedP || camera_suspect_) return 0.0;
  const double s = cfg_.gate_inflation_sigma * gate_p;
  return s * s;
}

double FaultMonitor::accel_bias_variance(double dt_s) const {
  if (camera_suspect_) return accel_.step_var;  // as for the gyro (a step is seen in the samples)
  const double p = is_bias(v_[kAccel].kind) && detected(v_[kAccel]) ? v_[kAccel].p : 0.0;
  const double s = cfg_.bias_inflation_gain * updates_.accel_error().norm() * p;
  return s * s * dt_s + accel_.step_var;
}

}  // namespace vifault::vio
