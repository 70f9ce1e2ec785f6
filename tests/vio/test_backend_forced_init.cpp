// Initialization: without a rest period the filter waits for rest, then starts anyway after
// static_init_timeout_s and flags it; the initial covariance of a static start and of a given
// state.
#include <doctest/doctest.h>

#include "vifault/core/camera.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/msckf.hpp"

using namespace vifault;

TEST_CASE("static init: a gyro ramp from the start forces initialization after the timeout") {
  vio::MsckfConfig cfg;
  cfg.static_init_timeout_s = 5.0;
  ImuCalib imu;
  vio::Msckf f(cfg, euroc_cam0(), euroc_cam1(), imu);
  const TimeNs t0 = 1000000000LL;
  TimeNs forced_at = -1;
  bool flagged = false;
  for (int i = 0; i <= 8 * 200; ++i) {
    const TimeNs t = t0 + i * 5000000LL;
    ImuSample s;
    s.t_ns = t;
    s.a_B = Vec3(kGravity, 0.0, 0.0);                  // at rest, body x up
    s.omega_B = Vec3(0.0, 0.2 * (i / 200.0), 0.0);     // 0.2 rad/s^2 ramp: never "at rest"
    f.add_imu(s);
    if (i % 10 == 0 && i > 0) {
      FrameObservations fo;
      fo.t_ns = t;
      fo.index = i / 10;
      const vio::FrameResult r = f.process_frame(fo);
      if (r.initialized && forced_at < 0) {
        forced_at = t;
        flagged = (r.health.flags & vio::kFlagForcedInit) != 0;
      }
    }
  }
  REQUIRE(forced_at > 0);
  // The first frame is at 0.05 s; forced init happens 5 s after it, not earlier.
  CHECK(forced_at - (t0 + 50000000LL) == doctest::Approx(5000000000LL).epsilon(0.011));
  CHECK(flagged);
}

TEST_CASE("static init: timeout 0 waits for rest forever") {
  vio::MsckfConfig cfg;
  cfg.static_init_timeout_s = 0.0;
  vio::Msckf f(cfg, euroc_cam0(), euroc_cam1(), ImuCalib{});
  bool init = false;
  for (int i = 0; i <= 8 * 200; ++i) {
    ImuSample s;
    s.t_ns = 1000000000LL + i * 5000000LL;
    s.a_B = Vec3(kGravity, 0.0, 0.0);
    s.omega_B = Vec3(0.0, 0.2 * (i / 200.0), 0.0);
    f.add_imu(s);
    if (i % 10 == 0 && i > 0) {
      FrameObservations fo;
      fo.t_ns = s.t_ns;
      init |= f.process_frame(fo).initialized;
    }
  }
  CHECK_FALSE(init);
}

TEST_CASE("initial covariance: init_sigma after a static start, given_init_sigma for a given state") {
  vio::MsckfConfig cfg;
  cfg.init_sigma = {0.02, 2e-3, 3e-3, 0.04, 5e-3, 0.07};
  cfg.given_init_sigma = {1e-3, 2e-4, 3e-4, 4e-4, 5e-5, 6e-4};
  const auto expect_diag = [](const Eigen::MatrixXd& P, const vio::InitSigmas& s) {
    const double want[15] = {s.rollpitch, s.rollpitch, s.yaw, s.pos, s.pos, s.pos, s.vel, s.vel,
                             s.vel,       s.bg,        s.bg,  s.bg,  s.ba,  s.ba,  s.ba};
    for (int i = 0; i < 15; ++i)
      CHECK(P(i, i) == doctest::Approx(want[i] * want[i]).epsilon(1e-12));
    CHECK(P.topLeftCorner<15, 15>().isDiagonal());
  };
  vio::Msckf given(cfg, euroc_cam0(), euroc_cam1(), ImuCalib{});
  vio::ImuState x0;
  x0.t_ns = 1000000000LL;
  given.initialize(x0);
  // Navigation (15) and the time offset, not estimated: its value and zero variance.
  REQUIRE(given.state().P.rows() == vio::kImuDim);
  expect_diag(given.state().P, cfg.given_init_sigma);
  CHECK(given.state().td_s == 0.0);
  CHECK(given.state().P.row(vio::kTimeOffsetIndex).isZero(0.0));

  // Static start: 1 s at rest, then a frame without observations at the end of the window (no
  // propagation interval, no update), so P is the initial covariance.
  vio::Msckf stat(cfg, euroc_cam0(), euroc_cam1(), ImuCalib{});
  TimeNs t = 0;
  for (int i = 0; i <= 200; ++i) {
    ImuSample s;
    s.t_ns = t = 1000000000LL + i * 5000000LL;
    s.a_B = Vec3(kGravity, 0.0, 0.0);
    stat.add_imu(s);
  }
  FrameObservations fo;
  fo.t_ns = t;
  REQUIRE(stat.process_frame(fo).initialized);
  REQUIRE(stat.state().P.rows() == vio::kImuDim);
  expect_diag(stat.state().P, cfg.init_sigma);

  // Estimated: the configured offset with its prior variance, uncorrelated.
  vio::MsckfConfig est = cfg;
  est.estimate_time_offset = true;
  est.time_offset_s = 0.004;
  est.time_offset_sigma_s = 0.002;
  vio::Msckf with_td(est, euroc_cam0(), euroc_cam1(), ImuCalib{});
  with_td.initialize(x0);
  CHECK(with_td.state().td_s == 0.004);
  CHECK(with_td.state().P(vio::kTimeOffsetIndex, vio::kTimeOffsetIndex) ==
        doctest::Approx(4e-6).epsilon(1e-12));
  CHECK(with_td.state().P.row(vio::kTimeOffsetIndex).head<15>().isZero(0.0));
}

TEST_CASE("msckf config: both sets of initial sigmas round-trip through JSON and are validated") {
  vio::MsckfConfig cfg;
  cfg.init_sigma.vel = 0.03;
  cfg.given_init_sigma.ba = 2e-3;
  const Json j = vio::to_json(cfg);
  CHECK(j.at("init_sigma_vel") == 0.03);
  CHECK(j.at("given_init_sigma_ba") == 2e-3);
  const vio::MsckfConfig back = vio::parse_msckf_config(j, "cfg.json");
  CHECK(back.init_sigma.vel == 0.03);
  CHECK(back.given_init_sigma.ba == 2e-3);
  CHECK(back.given_init_sigma.pos == cfg.given_init_sigma.pos);
  Json bad = j;
  bad["given_init_sigma_yaw"] = 0.0;
  try {
    (void)vio::parse_msckf_config(bad, "cfg.json");
    FAIL("a zero sigma was accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("given_init_sigma_yaw must be > 0") != std::string::npos);
  }
}
