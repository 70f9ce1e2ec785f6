// IMU synthesis: exactness (integration back to the ground truth), the noise model (Allan
// deviation), ground-truth biases and the optional sensor errors.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "vifault/sim/generators.hpp"
#include "vifault/sim/imu_synth.hpp"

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
