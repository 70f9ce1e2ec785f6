// Propagation: analytic Jacobian vs numeric, noise-free accuracy against an analytic motion,
// Monte Carlo covariance.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>

#include "numdiff.hpp"
#include "test_backend_util.hpp"
#include "../../vio/src/msckf/imu_step.hpp"
#include "../../vio/src/msckf/state_ops.hpp"
#include "vifault/vio/msckf.hpp"

using namespace vifault;
using namespace vifault::vio;

TEST_CASE("propagation step Jacobian matches central differences") {
  Rng rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    ImuState x;
    x.q_W_B = quat_exp(Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian()));
    x.p_W_B = Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    x.v_W_B = Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    x.bg = 0.01 * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    x.ba = 0.1 * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const Vec3 w0(0.5, -1.0, 2.0), w1(0.7, -0.8, 1.6), a0(9.0, 1.0, -2.0), a1(8.0, 1.5, -1.0);
    const double dt = trial < 3 ? 0.005 : 0.037;  // irregular spacing too
    ImuState y = x;
    Mat15 Phi, Qd;
    imu_step(y, w0, w1, a0, a1, dt, ImuNoise(), &Phi, &Qd);
    const Eigen::MatrixXd num = test::central_difference(
        [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
          return imu_boxminus(imu_step_mean(imu_boxplus(x, Vec15(d)), w0, w1, a0, a1, dt), y);
        },
        15, 1e-6);
    CHECK((num - Phi).cwiseAbs().maxCoeff() < 1e-7);
    // Qd is symmetric positive definite.
    CHECK((Qd - Qd.transpose()).norm() < 1e-18);
    CHECK(Eigen::SelfAdjointEigenSolver<Mat15>(Qd).eigenvalues().minCoeff() > 0.0);
  }
}

TEST_CASE("noise-free propagation follows the analytic motion, second order in dt") {
  const test::AnalyticMotion mo;
  auto run = [&](double rate_hz) {
    ImuState x = mo.state(0.0);
    const int n = static_cast<int>(5.0 * rate_hz);
    const double dt = 1.0 / rate_hz;
    for (int k = 0; k < n; ++k) {
      const ImuSample s0 = mo.ideal_imu(k * dt), s1 = mo.ideal_imu((k + 1) * dt);
      imu_step(x, s0.omega_B, s1.omega_B, s0.a_B, s1.a_B, dt, ImuNoise(), nullptr, nullptr);
    }
    const ImuState t = mo.state(n * dt);
    return std::pair((x.p_W_B - t.p_W_B).norm(), rotation_angle(x.q_W_B, t.q_W_B));
  };
  const auto [e200, r200] = run(200.0);
  const auto [e400, r400] = run(400.0);
  MESSAGE("noise-free 5 s: position error " << e200 << " m at 200 Hz, " << e400
                                              << " at 400 Hz; rotation " << r200 << " / " << r400
                                              << " rad");
  // 5 s of 1 m/s motion at 200 Hz: sub-millimetre, and the error falls ~4x when dt halves.
  CHECK(e200 < 1e-3);
  CHECK(r200 < 1e-4);
  CHECK(e400 < e200 / 3.0);
  CHECK(r400 < r200 / 3.0);
}

TEST_CASE("Monte Carlo covariance of propagation matches the predicted covariance") {
  const test::AnalyticMotion mo;
  const ImuNoise noise;  // EuRoC densities
  ImuCalib calib;
  MsckfConfig cfg;
  const double rate = 200.0, T = 2.0;
  const int n = static_cast<int>(T * rate);
  const int runs = 400;
  std::vector<ImuSample> ideal;
  for (int k = 0; k <= n; ++k) ideal.push_back(mo.ideal_imu(k / rate));
  const ImuState x0 = mo.state(0.0);
  const ImuState xT = mo.state(T);
  Mat15 P0 = Mat15::Zero();
  P0.diagonal().setConstant(1e-16);
  Eigen::Matrix<double, 15, 15> C = Mat15::Zero();
  Mat15 Ppred;
  Rng rng(11);
  for (int run = 0; run < runs; ++run) {
    Msckf f(cfg, euroc_cam0(), euroc_cam1(), calib);
    f.initialize(x0, P0);
    Vec3 bg = Vec3::Zero(), ba = Vec3::Zero();
    const double dt = 1.0 / rate;
    for (int k = 0; k <= n; ++k) {
      ImuSample s = ideal[static_cast<std::size_t>(k)];
      s.omega_B += bg + noise.gyro_noise_density / std::sqrt(dt) *
                            Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
      s.a_B += ba + noise.accel_noise_density / std::sqrt(dt) *
                        Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
      bg += noise.gyro_random_walk * std::sqrt(dt) * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
      ba += noise.accel_random_walk * std::sqrt(dt) * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
      f.add_imu(s);
    }
    FrameObservations fo;
    fo.t_ns = xT.t_ns;
    fo.has_left = fo.has_right = false;
    const FrameResult r = f.process_frame(fo);
    ImuState truth = xT;
    truth.bg = bg;
    truth.ba = ba;
    const Vec15 e = imu_boxminus(truth, r.state);
    C += e * e.transpose();
    Ppred = f.state().P.topLeftCorner<15, 15>();
  }
  C /= runs;
  // Variance estimates from 400 runs have a relative std of sqrt(2/400) = 7%: allow 3 sigma.
  for (int i = 0; i < 15; ++i) {
    CAPTURE(i);
    CHECK(C(i, i) / Ppred(i, i) > 0.79);
    CHECK(C(i, i) / Ppred(i, i) < 1.21);
  }
}
