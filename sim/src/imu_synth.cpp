#include "vifault/sim/imu_synth.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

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

/// Unit-variance band-limited noise on 6 axes (gyro x, y, z, accel x, y, z): the resonator of
/// ImuModel::Vibration per axis, y_k = a1 y_{k-1} + a2 y_{k-2} + s w_k with s the white-noise
/// std that gives var(y) = 1.
class Resonator6 {
 public:
  Resonator6(const ImuModel::Vibration& v, double dt, Rng& rng) {
    const double theta = 2.0 * std::numbers::pi * v.frequency_hz * dt;
    const double r = std::exp(-std::numbers::pi * v.bandwidth_hz * dt);
    a1_ = 2.0 * r * std::cos(theta);
    a2_ = -r * r;
    // Stationary variance of the AR(2) process for unit innovations (Box & Jenkins, Time
    // Series Analysis; checked against 2e6 simulated samples: 7.3732 vs 7.3736 at the defaults).
    const double var1 = (1.0 - a2_) / ((1.0 + a2_) * ((1.0 - a2_) * (1.0 - a2_) - a1_ * a1_));
    s_ = 1.0 / std::sqrt(var1);
    // Start from the stationary joint distribution of (y_{-1}, y_{-2}): unit variances and
    // lag-1 correlation rho1 = a1 / (1 - a2).
    const double rho1 = a1_ / (1.0 - a2_);
    const double c = std::sqrt(1.0 - rho1 * rho1);
    for (int i = 0; i < 6; ++i) {
      y2_[i] = rng.gaussian();
      y1_[i] = rho1 * y2_[i] + c * rng.gaussian();
    }
  }

  /// The next sample of the 6 axes.
  std::array<double, 6> next(Rng& rng) {
    std::array<double, 6> y;
    for (int i = 0; i < 6; ++i) {
      y[i] = a1_ * y1_[i] + a2_ * y2_[i] + s_ * rng.gaussian();
      y2_[i] = y1_[i];
      y1_[i] = y[i];
    }
    return y;
  }

 private:
  double a1_ = 0.0, a2_ = 0.0, s_ = 0.0;
  std::array<double, 6> y1_{}, y2_{};
};

}  // namespace

std::vector<std::string> vibration_problems(const ImuModel& model) {
  const ImuModel::Vibration& v = model.vibration;
  std::vector<std::string> p;
  if (!(v.accel_rms >= 0.0) || !std::isfinite(v.accel_rms))
    p.push_back("key 'imu.vibration.accel_rms_m_s2' must be a finite number >= 0");
  if (!(v.gyro_rms >= 0.0) || !std::isfinite(v.gyro_rms))
    p.push_back("key 'imu.vibration.gyro_rms_rad_s' must be a finite number >= 0");
  if (!(v.frequency_hz > 0.0) || !std::isfinite(v.frequency_hz))
    p.push_back("key 'imu.vibration.frequency_hz' must be > 0");
  else if (v.on() && !(v.frequency_hz < 0.5 * model.rate_hz))
    p.push_back(
        "key 'imu.vibration.frequency_hz' must be below the Nyquist frequency, half of "
        "'imu.rate_hz' (" +
        std::to_string(0.5 * model.rate_hz) + " Hz)");
  if (!(v.bandwidth_hz > 0.0) || !(v.bandwidth_hz < v.frequency_hz))
    p.push_back(
        "key 'imu.vibration.bandwidth_hz' must be > 0 and below "
        "'imu.vibration.frequency_hz'");
  return p;
}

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
  if (const auto problems = vibration_problems(model); !problems.empty())
    throw InputError("imu vibration: " + problems.front());
  // Vibration is IMU-only (see ImuModel::Vibration); with it off its stream is never drawn and
  // nothing is added, so the samples are those of a model without it, to the bit.
  const ImuModel::Vibration& vib = model.vibration;
  Rng r_vib = Rng::stream(noise_seed, "imu.vibration");
  std::optional<Resonator6> resonator;
  if (vib.on()) resonator.emplace(vib, dt, r_vib);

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
    Vec3 omega = Mg * ideal.omega_B + bg + sg_w * ng;
    Vec3 a = Ma * ideal.a_B + ba + sa_w * na;
    if (resonator) {
      const std::array<double, 6> y = resonator->next(r_vib);
      omega += vib.gyro_rms * Vec3(y[0], y[1], y[2]);
      a += vib.accel_rms * Vec3(y[3], y[4], y[5]);
    }
    s.omega_B = finish_triad(omega, model.gyro);
    s.a_B = finish_triad(a, model.accel);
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
