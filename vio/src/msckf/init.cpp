#include "init.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

namespace vifault::vio {

namespace {

/// 99.9 % quantile of chi-square with k degrees of freedom (Wilson-Hilferty; relative error
/// below 1e-3 for k >= 30).
double chi2_quantile_999(double k) {
  const double z = 3.090232306167813;  // normal 99.9 % quantile
  const double c = 2.0 / (9.0 * k);
  const double t = 1.0 - c + z * std::sqrt(c);
  return k * t * t * t;
}

}  // namespace

RestTest rest_test(const std::deque<ImuSample>& imu, TimeNs t_end_ns, const InitOptions& cfg,
                   const ImuCalib& calib, double multiple) {
  RestTest r;
  const TimeNs t_begin = t_end_ns - s_to_ns(cfg.static_window_s);
  Vec3 sa = Vec3::Zero(), sw = Vec3::Zero();
  for (const ImuSample& s : imu) {
    if (s.t_ns < t_begin || s.t_ns > t_end_ns) continue;
    sa += s.a_B;
    sw += s.omega_B;
    ++r.n;
  }
  r.enough_samples = r.n >= 3 && r.n >= 0.8 * cfg.static_window_s * calib.rate_hz;
  if (!r.enough_samples) return r;
  r.mean_a_B = sa / r.n;
  r.mean_omega_B = sw / r.n;
  double va = 0.0, vw = 0.0;  // two passes: exact zero for constant samples
  for (const ImuSample& s : imu) {
    if (s.t_ns < t_begin || s.t_ns > t_end_ns) continue;
    va += (s.a_B - r.mean_a_B).squaredNorm();
    vw += (s.omega_B - r.mean_omega_B).squaredNorm();
  }
  // White std per sample of the noise model, floored for noise-free models.
  const double rate_sqrt = std::sqrt(calib.rate_hz);
  const double sig_a =
      std::max(calib.noise.accel_noise_density * cfg.imu_noise_scale * rate_sqrt, 1e-4);
  const double sig_w =
      std::max(calib.noise.gyro_noise_density * cfg.imu_noise_scale * rate_sqrt, 1e-5);
  // (n - 1) sum s^2 = sum of squared deviations; bound: sigma^2 m^2 q(3 (n - 1)).
  const double q = chi2_quantile_999(3.0 * (r.n - 1));
  const double m2 = std::isfinite(multiple) ? multiple * multiple : 0.0;
  r.accel_ratio = m2 > 0.0 ? va / (sig_a * sig_a * m2 * q) : 0.0;
  r.gyro_ratio = m2 > 0.0 ? vw / (sig_w * sig_w * m2 * q) : 0.0;
  r.gravity_error = std::abs(r.mean_a_B.norm() - kGravity) / kGravity;
  r.at_rest = r.accel_ratio <= 1.0 && r.gyro_ratio <= 1.0 && r.gravity_error <= 0.05;
  return r;
}

std::optional<ImuState> drifting_gyro_initialize(const std::deque<ImuSample>& imu,
                                                 TimeNs t_end_ns, const InitOptions& cfg,
                                                 const ImuCalib& calib, Vec3& drift) {
  drift.setZero();
  const TimeNs t_begin = t_end_ns - s_to_ns(cfg.static_window_s);
  std::vector<const ImuSample*> w;
  for (const ImuSample& s : imu)
    if (s.t_ns >= t_begin && s.t_ns <= t_end_ns) w.push_back(&s);
  const double n = static_cast<double>(w.size());
  if (w.size() < 3 || n < 0.8 * cfg.static_window_s * calib.rate_hz) return std::nullopt;
  double tm = 0.0;
  Vec3 am = Vec3::Zero(), wm = Vec3::Zero();
  for (const ImuSample* s : w) {
    tm += ns_to_s(s->t_ns - t_begin);
    am += s->a_B;
    wm += s->omega_B;
  }
  tm /= n;
  am /= n;
  wm /= n;
  double stt = 0.0;
  Vec3 stw = Vec3::Zero();
  for (const ImuSample* s : w) {
    const double dt = ns_to_s(s->t_ns - t_begin) - tm;
    stt += dt * dt;
    stw += dt * (s->omega_B - wm);
  }
  if (!(stt > 0.0)) return std::nullopt;
  const Vec3 slope = stw / stt;
  double va = 0.0, vw = 0.0;
  for (const ImuSample* s : w) {
    const double dt = ns_to_s(s->t_ns - t_begin) - tm;
    va += (s->a_B - am).squaredNorm();
    vw += (s->omega_B - wm - slope * dt).squaredNorm();
  }
  const double rate_sqrt = std::sqrt(calib.rate_hz);
  const double sig_a =
      std::max(calib.noise.accel_noise_density * cfg.imu_noise_scale * rate_sqrt, 1e-4);
  const double sig_w =
      std::max(calib.noise.gyro_noise_density * cfg.imu_noise_scale * rate_sqrt, 1e-5);
  const double m2 = cfg.static_rest_multiple * cfg.static_rest_multiple;
  const bool at_rest = va <= sig_a * sig_a * m2 * chi2_quantile_999(3.0 * (n - 1)) &&
                       vw <= sig_w * sig_w * m2 * chi2_quantile_999(3.0 * (n - 2)) &&
                       std::abs(am.norm() - kGravity) <= 0.05 * kGravity;
  // The slope's sigma from the residual spread (at least the noise model's).
  const double sig_res = std::max(std::sqrt(vw / (3.0 * (n - 2))), sig_w);
  if (!at_rest || !(slope.norm() > 4.0 * sig_res / std::sqrt(stt))) return std::nullopt;
  ImuState x;
  x.t_ns = t_end_ns;
  x.q_W_B = Quat::FromTwoVectors(am.normalized(), Vec3::UnitZ()).normalized();
  x.bg = wm + slope * (ns_to_s(t_end_ns - t_begin) - tm);
  drift = slope;
  return x;
}

namespace {

std::optional<ImuState> initialize_if_at_rest(const std::deque<ImuSample>& imu, TimeNs t_end_ns,
                                              const InitOptions& cfg, const ImuCalib& calib,
                                              double multiple) {
  const RestTest r = rest_test(imu, t_end_ns, cfg, calib, multiple);
  if (!r.at_rest) return std::nullopt;
  ImuState x;
  x.t_ns = t_end_ns;
  // At rest the specific force is R_W_B^T (0, 0, g): rotate its direction onto +z.
  x.q_W_B = Quat::FromTwoVectors(r.mean_a_B.normalized(), Vec3::UnitZ()).normalized();
  x.bg = r.mean_omega_B;
  return x;
}

}  // namespace

std::optional<ImuState> static_initialize(const std::deque<ImuSample>& imu, TimeNs t_end_ns,
                                          const InitOptions& cfg, const ImuCalib& calib) {
  return initialize_if_at_rest(imu, t_end_ns, cfg, calib, cfg.static_rest_multiple);
}

std::optional<ImuState> initial_state(const std::deque<ImuSample>& imu, TimeNs t_frame_ns,
                                      TimeNs t_first_frame_ns, const InitOptions& cfg,
                                      const ImuCalib& calib, bool& forced, Vec3* gyro_drift) {
  forced = false;
  if (gyro_drift) {
    if (auto x = drifting_gyro_initialize(imu, t_frame_ns, cfg, calib, *gyro_drift)) return x;
  }
  if (auto x = static_initialize(imu, t_frame_ns, cfg, calib)) return x;
  if (!(cfg.static_init_timeout_s > 0.0) ||
      t_frame_ns - t_first_frame_ns < s_to_ns(cfg.static_init_timeout_s))
    return std::nullopt;
  // Opt-in blind start (e.g. a gyro fault from the start): the variance tests lifted.
  auto x =
      initialize_if_at_rest(imu, t_frame_ns, cfg, calib, std::numeric_limits<double>::infinity());
  forced = x.has_value();
  return x;
}

StillFrame make_still_frame(const FrameObservations& f) {
  StillFrame s;
  s.t_ns = f.t_ns;
  for (const FeatureObservation& o : f.obs)
    if (o.cam == 0 && o.uv.allFinite()) s.uv.emplace_back(o.id, o.uv);
  return s;
}

StillTest still_test(const std::deque<StillFrame>& frames, TimeNs t_end_ns,
                     const InitOptions& cfg) {
  StillTest r;
  if (!(cfg.static_still_max_px > 0.0)) return r;
  const TimeNs window = s_to_ns(cfg.dynamic_window_s);
  const TimeNs t_begin = t_end_ns - window;
  TimeNs t_first = t_end_ns;
  for (const StillFrame& f : frames)
    if (f.t_ns >= t_begin && f.t_ns <= t_end_ns) t_first = std::min(t_first, f.t_ns);
  if (t_end_ns - t_first < window * 9 / 10) return r;
  // Mean position of each track in the first and in the last third of the span.
  const TimeNs third = (t_end_ns - t_first) / 3;
  struct Sum {
    Vec2 uv = Vec2::Zero();
    int n = 0;
  };
  std::map<std::uint64_t, Sum> early, late;
  for (const StillFrame& f : frames) {
    if (f.t_ns < t_first || f.t_ns > t_end_ns) continue;
    const bool is_early = f.t_ns <= t_first + third, is_late = f.t_ns >= t_end_ns - third;
    if (!is_early && !is_late) continue;
    for (const auto& [id, uv] : f.uv) {
      Sum& s = (is_early ? early : late)[id];
      s.uv += uv;
      ++s.n;
    }
  }
  std::vector<double> d;
  for (const auto& [id, e] : early) {
    const auto l = late.find(id);
    if (l != late.end()) d.push_back((e.uv / e.n - l->second.uv / l->second.n).norm());
  }
  r.n = static_cast<int>(d.size());
  if (r.n < cfg.static_still_min_features) return r;
  // The 90th percentile, not the median: walking towards the scene moves the tracks near the
  // image centre hardly at all, those near its edges by pixels.
  auto q = d.begin() + static_cast<std::ptrdiff_t>(d.size() * 9 / 10);
  std::nth_element(d.begin(), q, d.end());
  r.p90_px = *q;
  r.still = r.p90_px <= cfg.static_still_max_px;
  return r;
}

Mat15 initial_covariance(const InitSigmas& s) {
  Mat15 P = Mat15::Zero();
  const double rp = s.rollpitch * s.rollpitch;
  P.diagonal() << rp, rp, s.yaw * s.yaw, Vec3::Constant(s.pos * s.pos),
      Vec3::Constant(s.vel * s.vel), Vec3::Constant(s.bg * s.bg), Vec3::Constant(s.ba * s.ba);
  return P;
}

}  // namespace vifault::vio
