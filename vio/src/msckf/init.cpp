#include "init.hpp"

#include <cmath>
#include <limits>

namespace vifault::vio {

std::optional<ImuState> static_initialize(const std::deque<ImuSample>& imu, TimeNs t_end_ns,
                                          const MsckfConfig& cfg, double imu_rate_hz) {
  const TimeNs t_begin = t_end_ns - s_to_ns(cfg.static_window_s);
  Vec3 sa = Vec3::Zero(), sw = Vec3::Zero(), saa = Vec3::Zero(), sww = Vec3::Zero();
  int n = 0;
  for (const ImuSample& s : imu) {
    if (s.t_ns < t_begin || s.t_ns > t_end_ns) continue;
    sa += s.a_B;
    sw += s.omega_B;
    saa += s.a_B.cwiseProduct(s.a_B);
    sww += s.omega_B.cwiseProduct(s.omega_B);
    ++n;
  }
  const double n_min = 0.8 * cfg.static_window_s * imu_rate_hz;
  if (n < 3 || n < n_min) return std::nullopt;
  const Vec3 ma = sa / n, mw = sw / n;
  const Vec3 va = (saa / n - ma.cwiseProduct(ma)).cwiseMax(0.0);
  const Vec3 vw = (sww / n - mw.cwiseProduct(mw)).cwiseMax(0.0);
  if (std::sqrt(va.sum()) > cfg.static_max_accel_std) return std::nullopt;
  if (std::sqrt(vw.sum()) > cfg.static_max_gyro_std) return std::nullopt;
  if (!(ma.norm() > 0.5 * kGravity && ma.norm() < 1.5 * kGravity)) return std::nullopt;
  ImuState x;
  x.t_ns = t_end_ns;
  // At rest the specific force is R_W_B^T (0, 0, g): rotate its direction onto +z.
  x.q_W_B = Quat::FromTwoVectors(ma.normalized(), Vec3::UnitZ()).normalized();
  x.bg = mw;
  return x;
}

std::optional<ImuState> initial_state(const std::deque<ImuSample>& imu, TimeNs t_frame_ns,
                                      TimeNs t_first_frame_ns, const MsckfConfig& cfg,
                                      double imu_rate_hz, bool& forced) {
  forced = false;
  if (auto x = static_initialize(imu, t_frame_ns, cfg, imu_rate_hz)) return x;
  if (!(cfg.static_init_timeout_s > 0.0) ||
      t_frame_ns - t_first_frame_ns < s_to_ns(cfg.static_init_timeout_s))
    return std::nullopt;
  // No rest period (e.g. a gyro fault from the start).
  MsckfConfig relaxed = cfg;
  relaxed.static_max_accel_std = std::numeric_limits<double>::infinity();
  relaxed.static_max_gyro_std = std::numeric_limits<double>::infinity();
  auto x = static_initialize(imu, t_frame_ns, relaxed, imu_rate_hz);
  forced = x.has_value();
  return x;
}

Mat15 initial_covariance(const InitSigmas& s) {
  Mat15 P = Mat15::Zero();
  const double rp = s.rollpitch * s.rollpitch;
  P.diagonal() << rp, rp, s.yaw * s.yaw, Vec3::Constant(s.pos * s.pos),
      Vec3::Constant(s.vel * s.vel), Vec3::Constant(s.bg * s.bg), Vec3::Constant(s.ba * s.ba);
  return P;
}

}  // namespace vifault::vio
