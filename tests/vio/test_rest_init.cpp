// Static initialization from the rig's noise model: it fires within 1 s of the start of rest,
// with the noise model's noise and with twice that (vibration), never on a moving stream; the
// blind start after a timeout is opt-in and fires while moving (the control).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "vifault/core/camera.hpp"
#include "vifault/sim/generators.hpp"
#include "vifault/sim/imu_synth.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/msckf.hpp"

using namespace vifault;

namespace {

constexpr double kPi = std::numbers::pi;

/// Minimum-jerk blend s(tau) on [0, 1] and its first two derivatives in tau.
void min_jerk(double tau, double& s, double& ds, double& dds) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
  dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
}

/// A head that moves (1.5 m, and a 60 deg turn, minimum jerk) for move_s, then rests; or a
/// take-off: climbing to 0.4 m/s (minimum jerk over 1.5 s) while swaying 5 cm at 0.5 Hz and
/// turning 10 deg at 0.3 Hz, for the whole stream.
class TestMotion final : public sim::Trajectory {
 public:
  TestMotion(bool takeoff, double move_s) : takeoff_(takeoff), move_s_(move_s) {}
  sim::Kinematics at(TimeNs t_ns) const override {
    const double t = ns_to_s(t_ns);
    sim::Kinematics k;
    double yaw = 0, dyaw = 0, ddyaw = 0;
    Vec3 p = Vec3(0, 0, 1.6), v = Vec3::Zero(), a = Vec3::Zero();
    if (!takeoff_) {
      double s, ds, dds;
      min_jerk(t / move_s_, s, ds, dds);
      const Vec3 d(1.2, 0.9, 0.0);
      p += s * d;
      v = ds / move_s_ * d;
      a = dds / (move_s_ * move_s_) * d;
      yaw = kPi / 3 * s;
      dyaw = kPi / 3 * ds / move_s_;
      ddyaw = kPi / 3 * dds / (move_s_ * move_s_);
    } else {
      const double T = 1.5, vz = 0.4;
      double s, ds, dds;
      min_jerk(t / T, s, ds, dds);
      // z: integral of vz * s(t / T); past T, constant climb at vz.
      const double tau = std::min(t / T, 1.0);
      const double int_s = T * (2.5 * std::pow(tau, 4) - 3.0 * std::pow(tau, 5) + std::pow(tau, 6));
      p.z() += vz * (int_s + std::max(0.0, t - T));
      v.z() = vz * s;
      a.z() = t < T ? vz * ds / T : 0.0;
      const double w = 2 * kPi * 0.5, A = 0.05;
      p.x() += A * std::sin(w * t);
      v.x() = A * w * std::cos(w * t);
      a.x() = -A * w * w * std::sin(w * t);
      const double wy = 2 * kPi * 0.3, Y = 10.0 * kPi / 180.0;
      yaw = Y * std::sin(wy * t);
      dyaw = Y * wy * std::cos(wy * t);
      ddyaw = -Y * wy * wy * std::sin(wy * t);
    }
    const Mat3 R0 = sim::R_level();
    const Mat3 R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix() * R0;
    k.T_W_B = Pose(R, p);
    k.v_W = v;
    k.a_W = a;
    k.omega_B = R0.transpose() * Vec3(0, 0, dyaw);
    k.alpha_B = R0.transpose() * Vec3(0, 0, ddyaw);
    return k;
  }
  TimeNs t_begin_ns() const override { return 0; }
  TimeNs t_end_ns() const override { return s_to_ns(30.0); }
  std::string name() const override { return "test motion"; }

 private:
  bool takeoff_;
  double move_s_;
};

/// Feeds `duration_s` of the trajectory's IMU (default model with `noise_factor` times its
/// white noise, seed) and a frame without observations every 50 ms into a filter that believes
/// the default noise model; returns the time of initialization [s], or -1.
double init_time_s(const sim::Trajectory& tr, double duration_s, double noise_factor,
                   std::uint64_t seed, const vio::MsckfConfig& cfg, bool* waiting_flag = nullptr) {
  sim::ImuModel m;
  m.noise.accel_noise_density *= noise_factor;
  m.noise.gyro_noise_density *= noise_factor;
  const std::size_t n = static_cast<std::size_t>(duration_s * m.rate_hz) + 1;
  const sim::ImuSynthesis s = sim::synthesize_imu(tr, m, seed, 0, n, false);
  ImuCalib calib;  // the filter's model: sensor.yaml of the rig, the default densities
  vio::Msckf f(cfg, euroc_cam0(), euroc_cam1(), calib);
  bool waiting = true;
  for (std::size_t i = 0; i < n; ++i) {
    f.add_imu(s.imu[i]);
    if (i % 10 == 0 && i > 0) {
      FrameObservations fo;
      fo.t_ns = s.imu[i].t_ns;
      fo.index = static_cast<std::int64_t>(i / 10);
      const vio::FrameResult r = f.process_frame(fo);
      if (r.initialized) {
        if (waiting_flag != nullptr) *waiting_flag = waiting;
        return ns_to_s(fo.t_ns);
      }
      waiting = waiting && (r.health.flags & vio::kFlagWaitingForRest) != 0 &&
                r.health.mode == vio::Mode::kUninitialized;
    }
  }
  if (waiting_flag != nullptr) *waiting_flag = waiting;
  return -1.0;
}

}  // namespace

TEST_CASE(
    "static init: fires within 1 s of rest onset, with the noise model and with 2x vibration") {
  const double move_s = 2.5;
  const TestMotion tr(false, move_s);
  const vio::MsckfConfig cfg;
  for (double factor : {1.0, 2.0}) {
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      bool waiting = false;
      const double t = init_time_s(tr, 6.0, factor, seed, cfg, &waiting);
      CAPTURE(factor);
      CAPTURE(seed);
      MESSAGE("noise x" << factor << " seed " << seed << ": initialized " << t - move_s
                        << " s after rest onset");
      CHECK(t > move_s);         // never while moving
      CHECK(t - move_s <= 1.0);  // within 1 s of the start of rest
      CHECK(waiting);            // until then every frame said "waiting for rest"
    }
  }
}

TEST_CASE(
    "static init: never on a moving take-off (0.4 m/s); the blind timeout would start there") {
  const TestMotion takeoff(true, 0.0);
  vio::MsckfConfig cfg;
  REQUIRE(cfg.static_init_timeout_s == 0.0);  // waiting for rest is the default
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    bool waiting = false;
    CHECK(init_time_s(takeoff, 10.0, 1.0, seed, cfg, &waiting) < 0.0);
    CHECK(waiting);
  }
  // Controls: the opt-in blind start initializes mid-flight after its timeout (what the filter
  // did by default), and a rest bound far above the noise model takes the sway for rest.
  vio::MsckfConfig blind = cfg;
  blind.static_init_timeout_s = 5.0;
  const double tb = init_time_s(takeoff, 10.0, 1.0, 1, blind);
  CHECK(tb == doctest::Approx(5.05).epsilon(0.01));
  vio::MsckfConfig loose = cfg;
  loose.static_rest_multiple = 1000.0;
  CHECK(init_time_s(takeoff, 10.0, 1.0, 1, loose) > 0.0);
}

TEST_CASE("static init: the rest test scales with the rig's noise model") {
  // The same 2x-noise rest stream: accepted against the default model, refused by a filter that
  // believes its IMU 4x quieter (imu_noise_scale 0.25: the bound on the std at 3 x 0.25 = 0.75
  // of the model, below the 2x in the data).
  const TestMotion tr(false, 2.5);
  vio::MsckfConfig cfg;
  CHECK(init_time_s(tr, 6.0, 2.0, 1, cfg) > 0.0);
  cfg.imu_noise_scale = 0.25;
  CHECK(init_time_s(tr, 6.0, 2.0, 1, cfg) < 0.0);
}
