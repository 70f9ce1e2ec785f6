// IMU synthesis: exactness (integration back to the ground truth), the noise model (Allan
// deviation), ground-truth biases, the optional sensor errors and the support's vibration.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>

#include "vifault/core/error.hpp"
#include "vifault/sim/generators.hpp"
#include "vifault/sim/imu_synth.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;
using namespace vifault::sim;

namespace {

ImuModel noise_free() {
  ImuModel m;
  m.white_noise = false;
  m.bias_walk = false;
  return m;
}

struct NavState {
  Quat q;
  Vec3 p, v;
};

/// RK4 on the IMU samples with step h = 2 dt: samples k, k+1, k+2 give the rates at the start,
/// middle and end of the step.
NavState integrate_rk4(const NavState& x0, const std::vector<ImuSample>& imu, std::size_t steps) {
  auto deriv = [](const NavState& x, const ImuSample& s, Vec4& dq, Vec3& dp, Vec3& dv) {
    const Quat w(0.0, s.omega_B.x(), s.omega_B.y(), s.omega_B.z());
    dq = 0.5 * (x.q * w).coeffs();
    dp = x.v;
    dv = x.q.normalized() * s.a_B + gravity_W();
  };
  auto add = [](const NavState& x, const Vec4& dq, const Vec3& dp, const Vec3& dv, double h) {
    NavState y;
    y.q.coeffs() = x.q.coeffs() + h * dq;
    y.p = x.p + h * dp;
    y.v = x.v + h * dv;
    return y;
  };
  NavState x = x0;
  for (std::size_t i = 0; i < steps; ++i) {
    const ImuSample &s0 = imu[2 * i], &s1 = imu[2 * i + 1], &s2 = imu[2 * i + 2];
    const double h = ns_to_s(s2.t_ns - s0.t_ns);
    Vec4 q1, q2, q3, q4;
    Vec3 p1, p2, p3, p4, v1, v2, v3, v4;
    deriv(x, s0, q1, p1, v1);
    deriv(add(x, q1, p1, v1, h / 2), s1, q2, p2, v2);
    deriv(add(x, q2, p2, v2, h / 2), s1, q3, p3, v3);
    deriv(add(x, q3, p3, v3, h), s2, q4, p4, v4);
    x.q.coeffs() += h / 6 * (q1 + 2 * q2 + 2 * q3 + q4);
    x.q.normalize();
    x.p += h / 6 * (p1 + 2 * p2 + 2 * p3 + p4);
    x.v += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
  }
  return x;
}

/// Overlapping Allan variance at cluster size m from the integral th (th[0] = 0,
/// th[k+1] = th[k] + y_k dt): sum (th[k+2m] - 2 th[k+m] + th[k])^2 / (2 tau^2 (N - 2m + 1)).
double allan_variance(const std::vector<double>& th, std::size_t m, double dt) {
  const std::size_t N = th.size() - 1;
  double s = 0.0;
  std::size_t c = 0;
  for (std::size_t k = 0; k + 2 * m <= N; ++k) {
    const double d = th[k + 2 * m] - 2.0 * th[k + m] + th[k];
    s += d * d;
    ++c;
  }
  const double tau = static_cast<double>(m) * dt;
  return s / (2.0 * tau * tau * static_cast<double>(c));
}

}  // namespace

TEST_CASE("ideal IMU at rest: specific force +g along body x (up), zero rate") {
  const auto tr = make_static(Pose(R_level(), Vec3(0, 0, 1.6)), 1.0);
  const auto s = synthesize_imu(*tr, noise_free(), 1, 1000, 3);
  REQUIRE(s.imu.size() == 3);
  CHECK(s.imu[0].t_ns == 1000);
  CHECK(s.imu[1].t_ns == 1000 + 5'000'000);
  CHECK((s.imu[2].a_B - Vec3(kGravity, 0, 0)).norm() < 1e-12);
  CHECK(s.imu[2].omega_B.norm() == 0.0);
}

TEST_CASE("noise-free IMU integrated from the true initial state reproduces 30 s of xr_walk") {
  XrWalkParams p;
  p.duration_s = 40.0;
  const auto tr = make_xr_walk(p);
  const std::size_t n = 6001;  // 30 s at 200 Hz
  const auto s = synthesize_imu(*tr, noise_free(), 1, 0, n);
  const GroundTruthState& g0 = s.groundtruth.front();
  const NavState x = integrate_rk4({g0.T_W_B.q, g0.T_W_B.p, g0.v_W_B}, s.imu, (n - 1) / 2);
  const GroundTruthState& g1 = s.groundtruth.back();
  const double dp = (x.p - g1.T_W_B.p).norm();
  const double dr = rotation_angle(x.q, g1.T_W_B.q) * 180.0 / std::numbers::pi;
  const double travelled = [&] {
    double d = 0;
    for (std::size_t k = 1; k < n; ++k)
      d += (s.groundtruth[k].T_W_B.p - s.groundtruth[k - 1].T_W_B.p).norm();
    return d;
  }();
  MESSAGE("30 s of xr_walk (" << travelled << " m walked): position error " << dp * 1e3
                              << " mm, attitude error " << dr << " deg");
  CHECK(travelled > 5.0);
  CHECK(dp < 0.005);
  CHECK(dr < 0.05);
}

TEST_CASE("ground truth biases are the biases inside the samples") {
  CircleParams cp;
  const auto tr = make_circle(cp);
  ImuModel m;
  m.white_noise = false;
  m.gyro.turn_on_sigma = 0.01;
  m.accel.bias_init = Vec3(0.1, -0.2, 0.05);
  const auto s = synthesize_imu(*tr, m, 5, 0, 2000);
  double max_g = 0, max_a = 0;
  for (std::size_t k = 0; k < s.imu.size(); ++k) {
    const ImuSample ideal = ideal_imu(tr->at(static_cast<TimeNs>(k) * 5'000'000), 0);
    max_g = std::max(max_g, (s.imu[k].omega_B - ideal.omega_B - s.groundtruth[k].bg).norm());
    max_a = std::max(max_a, (s.imu[k].a_B - ideal.a_B - s.groundtruth[k].ba).norm());
  }
  CHECK(max_g < 1e-15);
  CHECK(max_a < 1e-13);
  CHECK(s.groundtruth.front().bg.norm() > 1e-3);  // turn-on bias drawn
  CHECK((s.groundtruth.front().ba - Vec3(0.1, -0.2, 0.05)).norm() == 0.0);
  CHECK(s.groundtruth.back().ba != s.groundtruth.front().ba);  // random walk moves
}

TEST_CASE("noise streams are independent: switching white noise off keeps the bias walk") {
  const auto tr = make_static(Pose(), 100.0);
  ImuModel a, b;
  b.white_noise = false;
  const auto sa = synthesize_imu(*tr, a, 9, 0, 500), sb = synthesize_imu(*tr, b, 9, 0, 500);
  CHECK(sa.groundtruth.back().bg == sb.groundtruth.back().bg);
  CHECK(sa.groundtruth.back().ba == sb.groundtruth.back().ba);
  CHECK(sa.imu.back().omega_B != sb.imu.back().omega_B);
  const auto sc = synthesize_imu(*tr, a, 10, 0, 500);
  CHECK(sc.groundtruth.back().bg != sa.groundtruth.back().bg);
}

TEST_CASE("scale, misalignment, saturation and quantization") {
  CircleParams cp;
  const auto tr = make_circle(cp);
  ImuModel m = noise_free();
  m.gyro.scale = Vec3(0.01, 0.0, -0.02);
  m.gyro.misalignment = {0.001, 0, 0, 0, 0, 0.002};
  m.accel.saturation = 9.0;
  m.accel.resolution = 0.01;
  const auto s = synthesize_imu(*tr, m, 1, 0, 100);
  for (std::size_t k = 0; k < s.imu.size(); ++k) {
    const ImuSample ideal = ideal_imu(tr->at(static_cast<TimeNs>(k) * 5'000'000), 0);
    Mat3 M = Mat3::Identity();
    M(0, 0) = 1.01, M(2, 2) = 0.98, M(0, 1) = 0.001, M(2, 1) = 0.002;
    CHECK((s.imu[k].omega_B - M * ideal.omega_B).norm() < 1e-15);
    for (int i = 0; i < 3; ++i) {
      const double want = 0.01 * std::round(std::clamp(ideal.a_B[i], -9.0, 9.0) / 0.01);
      CHECK(s.imu[k].a_B[i] == doctest::Approx(want).epsilon(1e-12));
      CHECK(std::abs(s.imu[k].a_B[i]) <= 9.0);
    }
  }
  // Gravity (9.81 along body x) is clipped at 9 m/s^2.
  CHECK(s.imu[0].a_B.x() == doctest::Approx(9.0));
}

TEST_CASE("Allan deviation of a 2 h static record recovers the EuRoC noise densities") {
  // Record: 2 h at 200 Hz (1.44e6 samples per axis). White noise N read at tau = 0.1 s and
  // random walk K at tau = 150 s (gyro, 10x its N/K crossover of 15 s) or 20 s (accel, crossover
  // 1.2 s), each corrected for the other's term of sigma^2 = N^2/tau + K^2 tau/3. Estimates are
  // averaged over the three axes. Spread over seeds (measured, 4 h): K about 4%, N 0.1%; with 2 h
  // K scatters about 6%, so 25% is four of its standard deviations.
  ImuModel m;
  const double hours = 2.0, dt = 0.005;
  const std::size_t n = static_cast<std::size_t>(hours * 3600.0 / dt);
  const auto tr = make_static(Pose(), hours * 3600.0 + 1.0);
  const auto s = synthesize_imu(*tr, m, 2024, 0, n, false);
  for (int sensor = 0; sensor < 2; ++sensor) {
    const double N_true = sensor == 0 ? m.noise.gyro_noise_density : m.noise.accel_noise_density;
    const double K_true = sensor == 0 ? m.noise.gyro_random_walk : m.noise.accel_random_walk;
    const double tau_N = 0.1, tau_K = sensor == 0 ? 150.0 : 20.0;
    double N_sum = 0.0, K_sum = 0.0;
    std::vector<double> th(n + 1);
    for (int ax = 0; ax < 3; ++ax) {
      th[0] = 0.0;
      for (std::size_t k = 0; k < n; ++k)
        th[k + 1] = th[k] + (sensor == 0 ? s.imu[k].omega_B[ax] : s.imu[k].a_B[ax]) * dt;
      const double vN = allan_variance(th, static_cast<std::size_t>(tau_N / dt + 0.5), dt);
      const double vK = allan_variance(th, static_cast<std::size_t>(tau_K / dt + 0.5), dt);
      double N2 = vN * tau_N, K2 = 3.0 * vK / tau_K;
      for (int it = 0; it < 5; ++it) {
        N2 = tau_N * (vN - K2 * tau_N / 3.0);
        K2 = 3.0 * (vK - N2 / tau_K) / tau_K;
      }
      N_sum += std::sqrt(N2);
      K_sum += std::sqrt(std::max(K2, 0.0));
    }
    const double N_est = N_sum / 3.0, K_est = K_sum / 3.0;
    MESSAGE(std::string(sensor == 0 ? "gyro" : "accel") << ": white " << N_est << " (true " << N_true
                                             << "), random walk " << K_est << " (true " << K_true
                                             << ")");
    CHECK(std::abs(N_est / N_true - 1.0) < 0.05);
    CHECK(std::abs(K_est / K_true - 1.0) < 0.25);
  }
}

namespace {

ImuModel vibrating(double accel_rms, double gyro_rms) {
  ImuModel m = noise_free();
  m.vibration.accel_rms = accel_rms;
  m.vibration.gyro_rms = gyro_rms;
  return m;
}

/// Axis i of the vibration in sample k: gyro (i < 3) or accel (i >= 3) minus the ideal sample.
double vib_axis(const ImuSample& s, const ImuSample& ideal, int i) {
  return i < 3 ? s.omega_B[i] - ideal.omega_B[i] : s.a_B[i - 3] - ideal.a_B[i - 3];
}

std::string axis_name(int i) { return std::string(i < 3 ? "gyro " : "accel ") + "xyz"[i % 3]; }

/// The resonator's coefficients a1, a2 at sample period dt.
std::pair<double, double> ar2(const ImuModel::Vibration& v, double dt) {
  const double theta = 2.0 * std::numbers::pi * v.frequency_hz * dt;
  const double r = std::exp(-std::numbers::pi * v.bandwidth_hz * dt);
  return {2.0 * r * std::cos(theta), -r * r};
}

bool same_bytes(const std::vector<ImuSample>& a, const std::vector<ImuSample>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(ImuSample)) == 0;
}

std::string vibration_error(const Json& vib, double rate_hz = 200.0) {
  try {
    parse_simulate_config(Json{{"imu", {{"rate_hz", rate_hz}, {"vibration", vib}}}}, "cfg.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("vibration at rest: per-axis RMS as configured, mean specific force still gravity") {
  // 300 s at 200 Hz. The resonator's correlation time 1 / (pi B) makes the sample RMS scatter
  // about 0.7 % (1.6 % at 60 s), so 5 % is 7 of its standard deviations. The mean of N samples
  // of a stationary process has std rms sqrt(S(0) / N) with S(0) = sum of the autocorrelations
  // = s^2 / (1 - a1 - a2)^2 (0.45 here: almost no power near 0 Hz); 5 of those are allowed.
  const ImuModel m = vibrating(0.1, 0.01);
  const double dt = 0.005;
  const std::size_t n = 60000;
  const auto tr = make_static(Pose(R_level(), Vec3(0, 0, 1.6)), 301.0);
  const auto s = synthesize_imu(*tr, m, 3, 0, n, false);
  const ImuSample ideal = ideal_imu(tr->at(0), 0);
  const auto [a1, a2] = ar2(m.vibration, dt);
  const double var1 = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) * (1.0 - a2) - a1 * a1));
  const double sum_rho = 1.0 / var1 / ((1.0 - a1 - a2) * (1.0 - a1 - a2));
  const double rho1_true = a1 / (1.0 - a2);
  for (int i = 0; i < 6; ++i) {
    const double rms_true = i < 3 ? m.vibration.gyro_rms : m.vibration.accel_rms;
    double sum = 0.0, sum2 = 0.0, lag1 = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double x = vib_axis(s.imu[k], ideal, i);
      sum += x;
      sum2 += x * x;
      if (k > 0) lag1 += x * vib_axis(s.imu[k - 1], ideal, i);
    }
    const double mean = sum / static_cast<double>(n);
    const double rms = std::sqrt(sum2 / static_cast<double>(n));
    const double rho1 = lag1 / sum2;
    MESSAGE(axis_name(i) << ": rms " << rms << " (configured " << rms_true << "), mean " << mean
                         << ", lag-1 corr " << rho1 << " (model " << rho1_true << ")");
    CHECK(std::abs(rms / rms_true - 1.0) < 0.05);
    CHECK(std::abs(mean) < 5.0 * rms_true * std::sqrt(sum_rho / static_cast<double>(n)));
    // Lag-1 correlation 2 r cos(theta) / (1 + r^2) = 0.705: white noise would give 0.
    CHECK(std::abs(rho1 - rho1_true) < 0.02);
  }
  // Mean specific force along body x is still g (the ideal sample): 5 sigma is 1.4e-3 m/s^2.
  double mean_ax = 0.0;
  for (const ImuSample& x : s.imu) mean_ax += x.a_B.x() / static_cast<double>(n);
  CHECK(std::abs(mean_ax - kGravity) < 5.0 * 0.1 * std::sqrt(sum_rho / static_cast<double>(n)));
  CHECK(std::abs(mean_ax - kGravity) < 2e-3);
}

TEST_CASE("vibration spectrum: its power lies within 2 bandwidths of the resonance") {
  // 60 s at 200 Hz; DFT bins within f +- 2B = 15..35 Hz against the whole (Parseval). The
  // resonator's spectrum 1 / |1 - a1 e^-iw - a2 e^-2iw|^2 puts 86 % of its power there (white
  // noise: 20 %; a resonance at the wrong frequency: far less). Sampling scatter of the share is
  // about 1 %, so 4 % is allowed around the model's share.
  const ImuModel m = vibrating(0.1, 0.01);
  const double dt = 0.005, f = m.vibration.frequency_hz, B = m.vibration.bandwidth_hz;
  const std::size_t n = 12000;
  const double T = static_cast<double>(n) * dt;
  const auto tr = make_static(Pose(), 61.0);
  const auto s = synthesize_imu(*tr, m, 11, 0, n, false);
  const ImuSample ideal = ideal_imu(tr->at(0), 0);
  const auto [a1, a2] = ar2(m.vibration, dt);
  double in_band = 0.0, total = 0.0;
  for (int i = 0; i <= 100000; ++i) {
    const double w = std::numbers::pi * i / 100000.0;
    const std::complex<double> z = std::polar(1.0, -w);
    const double S = 1.0 / std::norm(1.0 - a1 * z - a2 * z * z);
    total += S;
    if (std::abs(w / (2.0 * std::numbers::pi * dt) - f) <= 2.0 * B) in_band += S;
  }
  const double share_model = in_band / total;
  const auto k_lo = static_cast<std::size_t>(std::ceil((f - 2.0 * B) * T));
  const auto k_hi = static_cast<std::size_t>(std::floor((f + 2.0 * B) * T));
  for (int i = 0; i < 6; ++i) {
    std::vector<double> x(n);
    double energy = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      x[k] = vib_axis(s.imu[k], ideal, i);
      energy += x[k] * x[k];
    }
    double band = 0.0;  // Goertzel per bin: |X_k|^2
    for (std::size_t kb = k_lo; kb <= k_hi; ++kb) {
      const double c = 2.0 * std::cos(2.0 * std::numbers::pi * static_cast<double>(kb) / n);
      double s1 = 0.0, s2 = 0.0;
      for (double v : x) {
        const double s0 = v + c * s1 - s2;
        s2 = s1;
        s1 = s0;
      }
      band += s1 * s1 + s2 * s2 - c * s1 * s2;
    }
    const double share = 2.0 * band / static_cast<double>(n) / energy;  // bins k and n - k
    MESSAGE(axis_name(i) << ": power share in " << f - 2 * B << ".." << f + 2 * B << " Hz " << share
                         << " (model " << share_model << ")");
    CHECK(share > 0.8);
    CHECK(std::abs(share - share_model) < 0.04);
  }
}

TEST_CASE("vibration starts stationary: the first samples already have the configured RMS") {
  // Over 2000 seeds x 3 axes the variance of sample 0 and sample 1 scatters 1.8 %; a resonator
  // started from rest would give var(y_0) = s^2 = 0.14 of the stationary value.
  const ImuModel m = vibrating(0.1, 0.0);
  const auto tr = make_static(Pose(), 1.0);
  const ImuSample ideal = ideal_imu(tr->at(0), 0);
  double v0 = 0.0, v1 = 0.0, c01 = 0.0;
  const int seeds = 2000;
  for (int seed = 0; seed < seeds; ++seed) {
    const auto s = synthesize_imu(*tr, m, static_cast<std::uint64_t>(seed), 0, 2, false);
    for (int i = 3; i < 6; ++i) {
      const double x0 = vib_axis(s.imu[0], ideal, i), x1 = vib_axis(s.imu[1], ideal, i);
      v0 += x0 * x0, v1 += x1 * x1, c01 += x0 * x1;
    }
  }
  const double cnt = 3.0 * seeds, want = 0.01;
  MESSAGE("var(sample 0) " << v0 / cnt << ", var(sample 1) " << v1 / cnt << " (want " << want
                           << "), corr " << c01 / std::sqrt(v0 * v1));
  CHECK(std::abs(v0 / cnt / want - 1.0) < 0.1);
  CHECK(std::abs(v1 / cnt / want - 1.0) < 0.1);
  const auto [a1, a2] = ar2(m.vibration, 0.005);
  CHECK(std::abs(c01 / std::sqrt(v0 * v1) - a1 / (1.0 - a2)) < 0.05);
}

TEST_CASE("vibration off is the model without it, to the byte; on, it leaves the other streams") {
  CircleParams cp;
  const auto tr = make_circle(cp);
  ImuModel plain;  // white noise, bias walk
  plain.gyro.turn_on_sigma = 0.01;
  plain.accel.resolution = 1e-4;
  ImuModel off = plain;
  off.vibration.frequency_hz = 40.0;
  off.vibration.bandwidth_hz = 2.0;
  const auto sp = synthesize_imu(*tr, plain, 8, 0, 2000), so = synthesize_imu(*tr, off, 8, 0, 2000);
  CHECK(same_bytes(sp.imu, so.imu));
  CHECK(sp.groundtruth.back().bg == so.groundtruth.back().bg);

  // On: the biases are unchanged and the difference is the vibration of a noise-free model.
  ImuModel on = plain;
  on.accel.resolution = 0.0;
  ImuModel on_free = vibrating(0.1, 0.01);
  on.vibration = on_free.vibration;
  ImuModel base = plain;
  base.accel.resolution = 0.0;
  const auto sb = synthesize_imu(*tr, base, 8, 0, 2000), sv = synthesize_imu(*tr, on, 8, 0, 2000);
  const auto sf = synthesize_imu(*tr, on_free, 8, 0, 2000);
  CHECK(sv.groundtruth.back().bg == sb.groundtruth.back().bg);
  CHECK(sv.groundtruth.back().ba == sb.groundtruth.back().ba);
  double max_dg = 0.0, max_da = 0.0, rms_a = 0.0;
  for (std::size_t k = 0; k < sv.imu.size(); ++k) {
    const ImuSample ideal = ideal_imu(tr->at(static_cast<TimeNs>(k) * 5'000'000), 0);
    const Vec3 vg = sf.imu[k].omega_B - ideal.omega_B, va = sf.imu[k].a_B - ideal.a_B;
    max_dg = std::max(max_dg, (sv.imu[k].omega_B - sb.imu[k].omega_B - vg).norm());
    max_da = std::max(max_da, (sv.imu[k].a_B - sb.imu[k].a_B - va).norm());
    rms_a += va.squaredNorm() / (3.0 * static_cast<double>(sv.imu.size()));
  }
  CHECK(max_dg < 1e-15);
  CHECK(max_da < 1e-13);
  CHECK(std::sqrt(rms_a) > 0.08);  // the vibration is there

  // The gyro's vibration switched off leaves the accelerometer's draws in place.
  ImuModel accel_only = on_free;
  accel_only.vibration.gyro_rms = 0.0;
  const auto sa = synthesize_imu(*tr, accel_only, 8, 0, 2000);
  CHECK(sa.imu.back().a_B == sf.imu.back().a_B);
  CHECK(sa.imu.back().omega_B == ideal_imu(tr->at(1999 * 5'000'000LL), 0).omega_B);
}

TEST_CASE("vibration is deterministic per seed, clipped and quantized like the rest") {
  const auto tr = make_static(Pose(), 20.0);
  ImuModel m = vibrating(0.1, 0.01);
  m.gyro.saturation = 0.01;
  m.accel.resolution = 0.01;
  const auto a = synthesize_imu(*tr, m, 21, 0, 3000), b = synthesize_imu(*tr, m, 21, 0, 3000);
  const auto c = synthesize_imu(*tr, m, 22, 0, 3000);
  CHECK(same_bytes(a.imu, b.imu));
  CHECK_FALSE(same_bytes(a.imu, c.imu));
  int clipped = 0;
  for (const ImuSample& s : a.imu)
    for (int i = 0; i < 3; ++i) {
      CHECK(std::abs(s.omega_B[i]) <= 0.01);
      clipped += std::abs(s.omega_B[i]) == 0.01;
      CHECK(s.a_B[i] == 0.01 * std::round(s.a_B[i] / 0.01));
    }
  CHECK(clipped > 500);  // a 1-sigma clip cuts about 32 % of 9000 values
}

TEST_CASE("vibration config: keys round-trip, bad values are rejected with the key named") {
  SimulateConfig c;
  c.imu.vibration = {0.1, 0.01, 30.0, 4.0};
  const SimulateConfig d = parse_simulate_config(to_json(c), "rt");
  CHECK(d.imu.vibration.accel_rms == 0.1);
  CHECK(d.imu.vibration.gyro_rms == 0.01);
  CHECK(d.imu.vibration.frequency_hz == 30.0);
  CHECK(d.imu.vibration.bandwidth_hz == 4.0);
  CHECK(to_json(c)["imu"]["vibration"]["accel_rms_m_s2"] == 0.1);
  CHECK(to_json(SimulateConfig())["imu"]["vibration"]["frequency_hz"] == 25.0);

  auto names = [](const std::string& err, const std::string& key) {
    INFO(err);
    return err.find("'imu.vibration." + key + "'") != std::string::npos;
  };
  CHECK(names(vibration_error({{"accel_rms_m_s2", -0.1}}), "accel_rms_m_s2"));
  CHECK(names(vibration_error({{"gyro_rms_rad_s", -1.0}}), "gyro_rms_rad_s"));
  CHECK(names(vibration_error({{"gyro_rms_rad_s", "high"}}), "gyro_rms_rad_s"));
  CHECK(names(vibration_error({{"accel_rms_m_s2", 0.1}, {"frequency_hz", 0.0}}), "frequency_hz"));
  CHECK(names(vibration_error({{"accel_rms_m_s2", 0.1}, {"frequency_hz", 100.0}}),
              "frequency_hz"));  // Nyquist at 200 Hz
  CHECK(vibration_error({{"accel_rms_m_s2", 0.1}, {"frequency_hz", 100.0}}).find("Nyquist") !=
        std::string::npos);
  CHECK(names(vibration_error({{"accel_rms_m_s2", 0.1}, {"bandwidth_hz", 0.0}}), "bandwidth_hz"));
  CHECK(names(vibration_error({{"accel_rms_m_s2", 0.1}, {"bandwidth_hz", 25.0}}), "bandwidth_hz"));
  CHECK(names(vibration_error({{"amplitude", 0.1}}), "amplitude"));
  CHECK(vibration_error({{"accel_rms_m_s2", 0.1}, {"frequency_hz", 99.0}}).empty());
  // Off, the Nyquist limit does not apply: a 40 Hz IMU keeps the 25 Hz default.
  CHECK(vibration_error(Json::object(), 40.0).empty());
  CHECK(names(vibration_error({{"gyro_rms_rad_s", 0.01}}, 40.0), "frequency_hz"));

  // A model built in code is checked by the synthesis too.
  ImuModel m = vibrating(0.1, 0.0);
  m.vibration.bandwidth_hz = -1.0;
  const auto tr = make_static(Pose(), 1.0);
  CHECK_THROWS_WITH_AS(synthesize_imu(*tr, m, 1, 0, 10),
                       doctest::Contains("'imu.vibration.bandwidth_hz'"), InputError);
}
