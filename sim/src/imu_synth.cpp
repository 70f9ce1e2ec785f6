#include "vifault/sim/imu_synth.hpp"

#include <algorithm>
#include <cmath>

#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"

namespace vifault::sim {

Mat3 TriadModel::M() const {
  Mat3 m = Mat3::Identity();
  m.diagonal() += scale;
  const auto& e = misalignment;
  m(0, 1) = e[0], m(0, 2) = e[1], m(1, 0) = e[2], m(1, 2) = e[3], m(2, 0) = e[4], m(2, 1) = e[5];
  return m;
}

TimeNs imu_period_ns(double rate_hz) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw InputError("imu rate_hz must be a positive finite number");
  return static_cast<TimeNs>(std::llround(1e9 / rate_hz));
}

ImuSample ideal_imu(const Kinematics& k, TimeNs t_ns) {
  ImuSample s;
  s.t_ns = t_ns;
  s.omega_B = k.omega_B;
  s.a_B = k.T_W_B.q.conjugate() * (k.a_W - gravity_W());
  return s;
}

namespace {

Vec3 gauss3(Rng& r) {
  const double x = r.gaussian(), y = r.gaussian(), z = r.gaussian();
  return Vec3(x, y, z);
}

Vec3 finish_triad(const Vec3& x, const TriadModel& m) {
  Vec3 y = x;
  for (int i = 0; i < 3; ++i) {
    if (m.saturation > 0.0) y[i] = std::clamp(y[i], -m.saturation, m.saturation);
    if (m.resolution > 0.0) y[i] = m.resolution * std::round(y[i] / m.resolution);
  }
  return y;
}

}  // namespace

ImuSynthesis synthesize_imu(const Trajectory& traj, const ImuModel& model,
                            std::uint64_t noise_seed, TimeNs t0_ns, std::size_t n,
                            bool with_groundtruth) {
  const TimeNs dt_ns = imu_period_ns(model.rate_hz);
  const double dt = ns_to_s(dt_ns);
  Rng rg_white = Rng::stream(noise_seed, "imu.gyro_noise");
  Rng ra_white = Rng::stream(noise_seed, "imu.accel_noise");
  Rng rg_walk = Rng::stream(noise_seed, "imu.gyro_bias_walk");
  Rng ra_walk = Rng::stream(noise_seed, "imu.accel_bias_walk");
  Rng rg_on = Rng::stream(noise_seed, "imu.gyro_turn_on");
  Rng ra_on = Rng::stream(noise_seed, "imu.accel_turn_on");

  Vec3 bg = model.gyro.bias_init + model.gyro.turn_on_sigma * gauss3(rg_on);
  Vec3 ba = model.accel.bias_init + model.accel.turn_on_sigma * gauss3(ra_on);
  const double sg_w = model.white_noise ? model.noise.gyro_noise_density / std::sqrt(dt) : 0.0;
  const double sa_w = model.white_noise ? model.noise.accel_noise_density / std::sqrt(dt) : 0.0;
  const double sg_rw = model.bias_walk ? model.noise.gyro_random_walk * std::sqrt(dt) : 0.0;
  const double sa_rw = model.bias_walk ? model.noise.accel_random_walk * std::sqrt(dt) : 0.0;
  const Mat3 Mg = model.gyro.M(), Ma = model.accel.M();

  ImuSynthesis out;
  out.imu.resize(n);
  if (with_groundtruth) out.groundtruth.resize(n);
  const TimeNs traj_t0 = traj.t_begin_ns();
  for (std::size_t k = 0; k < n; ++k) {
    const TimeNs off = static_cast<TimeNs>(k) * dt_ns;
    const Kinematics kin = traj.at(traj_t0 + off);
    const ImuSample ideal = ideal_imu(kin, t0_ns + off);
    ImuSample& s = out.imu[k];
    s.t_ns = ideal.t_ns;
    // Draw every stream every sample even when its sigma is 0, so that switching one source
    // off never shifts another's draws.
    const Vec3 ng = gauss3(rg_white), na = gauss3(ra_white);
    s.omega_B = finish_triad(Mg * ideal.omega_B + bg + sg_w * ng, model.gyro);
    s.a_B = finish_triad(Ma * ideal.a_B + ba + sa_w * na, model.accel);
    if (with_groundtruth) {
      GroundTruthState& g = out.groundtruth[k];
      g.t_ns = s.t_ns;
      g.T_W_B = kin.T_W_B;
      g.v_W_B = kin.v_W;
      g.bg = bg;
      g.ba = ba;
    }
    bg += sg_rw * gauss3(rg_walk);
    ba += sa_rw * gauss3(ra_walk);
  }
  return out;
}

}  // namespace vifault::sim
