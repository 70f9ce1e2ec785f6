#include "preintegration.hpp"

#include "imu_step.hpp"

namespace vifault::vio {

namespace {

/// The IMU at time t, linearly interpolated between the samples around it.
ImuSample sample_at(const std::vector<ImuSample>& s, std::size_t i1, TimeNs t) {
  const ImuSample& b = s[i1];
  if (i1 == 0 || b.t_ns == t) return ImuSample{t, b.omega_B, b.a_B};
  const ImuSample& a = s[i1 - 1];
  const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return ImuSample{t, a.omega_B + u * (b.omega_B - a.omega_B), a.a_B + u * (b.a_B - a.a_B)};
}

}  // namespace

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

}  // namespace vifault::vio
