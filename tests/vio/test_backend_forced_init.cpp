// Static initialization when there is no rest period: the filter waits for rest, then starts
// anyway after static_init_timeout_s and flags it.
#include <doctest/doctest.h>

#include "vifault/core/camera.hpp"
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
