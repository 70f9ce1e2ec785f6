#include "propagator.hpp"

#include <algorithm>
#include <vector>

#include "imu_step.hpp"
#include "state_ops.hpp"

namespace vifault::vio {

namespace {

bool finite_sample(const ImuSample& s, const MsckfConfig& c) {
  return s.omega_B.allFinite() && s.a_B.allFinite() &&
         s.omega_B.cwiseAbs().maxCoeff() <= c.max_imu_abs_gyro &&
         s.a_B.cwiseAbs().maxCoeff() <= c.max_imu_abs_accel;
}

}  // namespace

ImuPropagator::ImuPropagator(const MsckfConfig& cfg, const ImuNoise& noise)
    : cfg_(cfg), noise_(noise) {
  noise_.gyro_noise_density *= cfg.imu_noise_scale;
  noise_.gyro_random_walk *= cfg.imu_noise_scale;
  noise_.accel_noise_density *= cfg.imu_noise_scale;
  noise_.accel_random_walk *= cfg.imu_noise_scale;
  base_ = noise_;
}

void ImuPropagator::set_noise_inflation(double gyro, double accel) {
  noise_ = base_;
  noise_.gyro_noise_density *= std::max(1.0, gyro);
  noise_.accel_noise_density *= std::max(1.0, accel);
}

bool ImuPropagator::acceptable(const ImuSample& s, std::uint32_t& flags) const {
  if (!finite_sample(s, cfg_)) {
    flags |= kFlagImuNonFinite;
    return false;
  }
  if (!imu_.empty() && s.t_ns <= imu_.back().t_ns) {
    flags |= kFlagImuOutOfOrder;
    return false;
  }
  return true;
}

bool ImuPropagator::add(const ImuSample& s, std::optional<TimeNs> t_state_ns,
                        std::uint32_t& flags) {
  if (!acceptable(s, flags)) return false;
  imu_.push_back(s);
  // Bound memory whatever the input (no frames, no initialization).
  const TimeNs keep = s_to_ns(cfg_.static_window_s + 2.0);
  while (imu_.size() > 2 && imu_.front().t_ns < s.t_ns - keep &&
         (!t_state_ns || imu_[1].t_ns <= *t_state_ns))
    imu_.pop_front();
  return true;
}

void ImuPropagator::propagate(FilterState& s, TimeNs t_ns, FrameHealth& h) {
  ImuState& x = s.imu;
  if (t_ns <= x.t_ns) return;
  if (imu_.empty()) h.flags |= kFlagNoImu;
  const TimeNs gap_ns = s_to_ns(cfg_.imu_gap_max_s);
  auto by_t = [](const ImuSample& a, TimeNs t) { return a.t_ns < t; };
  // Segment boundaries: the state time, every sample strictly inside, the target time.
  std::vector<TimeNs> nodes{x.t_ns};
  for (auto it = std::upper_bound(imu_.begin(), imu_.end(), x.t_ns,
                                  [](TimeNs t, const ImuSample& a) { return t < a.t_ns; });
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
                                    [](TimeNs t, const ImuSample& a) { return t < a.t_ns; });
    const ImuSample* prev = it_prev != imu_.begin() ? &*(it_prev - 1) : nullptr;
    FejStart fs;
    const FejStart* fej = nullptr;
    if (k == 0 && cfg_.fej) {
      fs.q_W_B = s.q_fej;
      fs.dp = x.p_W_B - s.p_fej;
      fs.dv = x.v_W_B - s.v_fej;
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
      imu_step(x, prev->omega_B, prev->omega_B, prev->a_B, prev->a_B, dt, noise_, &Phi, &Qd, fej);
    } else {
      fallback = true;
      h.imu_gap_s =
          std::max(h.imu_gap_s, ns_to_s((next ? next->t_ns : tb) - (prev ? prev->t_ns : ta)));
      fallback_step(x, prev ? prev->omega_B : x.bg, dt, cfg_.fallback_accel_sigma,
                    cfg_.fallback_gyro_sigma, noise_, &Phi, &Qd);
    }
    Phi_tot = Phi * Phi_tot;
    Q_tot = Phi * Q_tot * Phi.transpose() + Qd;
  }
  x.t_ns = t_ns;
  if (fallback) h.flags |= kFlagImuGap;
  propagate_covariance(s, Phi_tot, Q_tot);
  s.q_fej = x.q_W_B;
  s.p_fej = x.p_W_B;
  s.v_fej = x.v_W_B;
  // Keep the last sample at or before the state time (the next interval interpolates from it).
  while (imu_.size() > 1 && imu_[1].t_ns <= x.t_ns) imu_.pop_front();
}

}  // namespace vifault::vio
