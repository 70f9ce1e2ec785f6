// Trajectory generators: analytic derivatives vs finite differences, xr_walk properties, and
// the spline fit of a recorded EuRoC trajectory.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "test_util.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/sim/generators.hpp"

using namespace vifault;
using namespace vifault::sim;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct FdErrors {
  double v = 0, a = 0, omega = 0, alpha = 0;
};

/// Central differences with step h: of the pose (-> v, omega) and of the analytic first
/// derivatives (-> a, alpha). Truncation error is h^2/6 * (third derivative) where smooth; at a
/// jerk discontinuity of size J (C2 joins), the difference of v is off by at most h*J/2.
FdErrors max_fd_errors(const Trajectory& tr, int n, std::uint64_t seed, TimeNs h_ns) {
  Rng rng(seed);
  FdErrors e;
  const double h = ns_to_s(h_ns);
  const TimeNs t0 = tr.t_begin_ns() + h_ns, t1 = tr.t_end_ns() - h_ns;
  for (int i = 0; i < n; ++i) {
    const TimeNs t = t0 + static_cast<TimeNs>(rng.uniform() * static_cast<double>(t1 - t0));
    const Kinematics k = tr.at(t), kp = tr.at(t + h_ns), km = tr.at(t - h_ns);
    const Vec3 v_fd = (kp.T_W_B.p - km.T_W_B.p) / (2 * h);
    const Vec3 a_fd = (kp.v_W - km.v_W) / (2 * h);
    const Vec3 w_fd = quat_log(km.T_W_B.q.conjugate() * kp.T_W_B.q) / (2 * h);
    const Vec3 al_fd = (kp.omega_B - km.omega_B) / (2 * h);
    e.v = std::max(e.v, (v_fd - k.v_W).norm());
    e.a = std::max(e.a, (a_fd - k.a_W).norm());
    e.omega = std::max(e.omega, (w_fd - k.omega_B).norm());
    e.alpha = std::max(e.alpha, (al_fd - k.alpha_B).norm());
  }
  return e;
}

void check_fd(const Trajectory& tr, double tol_v, double tol_a, double tol_w, double tol_al) {
  const FdErrors e = max_fd_errors(tr, 3000, 11, 10000);  // h = 10 us
  INFO(tr.name() << ": v " << e.v << " a " << e.a << " omega " << e.omega << " alpha "
                 << e.alpha);
  CHECK(e.v < tol_v);
  CHECK(e.a < tol_a);
  CHECK(e.omega < tol_w);
  CHECK(e.alpha < tol_al);
}

}  // namespace

TEST_CASE("R_level: body z forward (W +x), body x up, right-handed") {
  const Mat3 R = R_level();
  CHECK((R * Vec3::UnitZ() - Vec3::UnitX()).norm() < 1e-15);
  CHECK((R * Vec3::UnitX() - Vec3::UnitZ()).norm() < 1e-15);
  CHECK(R.determinant() == doctest::Approx(1.0));
  // EuRoC cam0 looks along body +z: the headset camera looks horizontally.
}

TEST_CASE("analytic derivatives match finite differences for every generator") {
  // Smooth generators: truncation h^2/6 * jerk ~ 1e-10 * 100 -> 1e-8; roundoff eps*|p|/h.
  // At C2 joins (jerk jumps <= ~100 m/s^3 or rad/s^3) the a/alpha difference is off by up to
  // h*J/2 = 5e-4.
  SUBCASE("xr_walk") {
    XrWalkParams p;
    p.duration_s = 120.0;
    check_fd(*make_xr_walk(p), 1e-6, 1e-3, 1e-6, 1e-3);
  }
  SUBCASE("circle") {
    CircleParams p;
    check_fd(*make_circle(p), 1e-6, 1e-6, 1e-6, 1e-6);
  }
  SUBCASE("static") {
    // omega: the rounding of q^-1 q (a few eps, FMA or not) over 2h = 2e-5 s, eps / 2h ~ 1e-11.
    check_fd(*make_static(Pose(R_level(), Vec3(1, 2, 1.6)), 10.0), 1e-12, 1e-12, 1e-11, 1e-12);
  }
  SUBCASE("file spline (circle sampled at 20 Hz)") {
    CircleParams cp;
    const auto c = make_circle(cp);
    std::vector<StampedPose> poses;
    for (TimeNs t = 0; t <= s_to_ns(30.0); t += 50'000'000) poses.push_back({t, c->at(t).T_W_B});
    const SplineTrajectory s(poses);
    CHECK(s.knot_dt_ns() == 50'000'000);
    // Jerk of a cubic B-spline jumps at knots by ~ (third difference)/dt^3, small here.
    check_fd(s, 1e-6, 1e-3, 1e-6, 1e-3);
  }
}

TEST_CASE("xr_walk: rest, box, eye height, speeds, look-around and rates") {
  XrWalkParams p;
  p.duration_s = 600.0;
  const auto tr = make_xr_walk(p);
  double max_hspeed = 0, max_a = 0, max_w = 0, max_alpha = 0, max_pitch = 0, max_roll = 0;
  double z_min = 1e9, z_max = -1e9, max_yaw_rate = 0;
  double walking_s = 0, fast_s = 0;
  bool inside = true;
  const TimeNs dt = 5'000'000;
  for (TimeNs t = 0; t <= tr->t_end_ns(); t += dt) {
    const Kinematics k = tr->at(t);
    const Vec3& pos = k.T_W_B.p;
    for (int i = 0; i < 3; ++i)
      inside = inside && pos[i] >= p.box_min_m[i] && pos[i] <= p.box_max_m[i];
    z_min = std::min(z_min, pos.z());
    z_max = std::max(z_max, pos.z());
    const double hs = k.v_W.head<2>().norm();
    max_hspeed = std::max(max_hspeed, hs);
    if (hs > 0.3) walking_s += ns_to_s(dt);
    if (hs > 0.8) fast_s += ns_to_s(dt);
    max_a = std::max(max_a, k.a_W.norm());
    max_w = std::max(max_w, k.omega_B.norm());
    max_alpha = std::max(max_alpha, k.alpha_B.norm());
    const Vec3 fwd = k.T_W_B.R().col(2), up = k.T_W_B.R().col(0);
    max_pitch = std::max(max_pitch, std::abs(std::asin(fwd.z())));
    // roll: angle of the head's up axis out of the vertical plane through the view direction
    const Vec3 right = fwd.cross(Vec3::UnitZ()).normalized();
    max_roll = std::max(max_roll, std::abs(std::asin(std::clamp(up.dot(right), -1.0, 1.0))));
    max_yaw_rate = std::max(max_yaw_rate, std::abs((k.T_W_B.R() * k.omega_B).z()));
    if (t <= s_to_ns(p.rest_s)) {
      CHECK(k.v_W.norm() == 0.0);
      CHECK(k.omega_B.norm() == 0.0);
      CHECK(k.a_W.norm() == 0.0);
    }
  }
  MESSAGE("hspeed " << max_hspeed << " a " << max_a << " w " << max_w << " alpha " << max_alpha
                 << " pitch " << max_pitch / kDeg << " roll " << max_roll / kDeg << " z "
                 << z_min << ".." << z_max << " walking " << walking_s << " s");
  CHECK(inside);
  CHECK(z_min >= 1.5);
  CHECK(z_max <= 1.8);
  CHECK(max_hspeed <= 1.2);
  CHECK(max_hspeed >= 0.9);         // cruises near the top of the range at least once
  CHECK(walking_s > 0.25 * 600.0);  // walks a good part of the time...
  CHECK(walking_s < 0.85 * 600.0);  // ...and pauses at work spots
  CHECK(fast_s > 0.0);
  CHECK(max_pitch <= 25.0 * kDeg + 1e-9);
  CHECK(max_pitch >= 15.0 * kDeg);
  CHECK(max_roll <= 7.0 * kDeg);  // 5 deg look roll + 1.5 deg gait roll
  // Real heads: up to ~3-4 rad/s in quick turns, linear accelerations of a few m/s^2.
  CHECK(max_w < 4.0);
  CHECK(max_yaw_rate > 1.0);
  CHECK(max_a < 6.0);
  CHECK(max_alpha < 40.0);
}

TEST_CASE("xr_walk: head bob near the step frequency while walking") {
  XrWalkParams p;
  p.duration_s = 300.0;
  const auto tr = make_xr_walk(p);
  std::vector<double> az;
  double zmin = 1e9, zmax = -1e9;
  const double dt = 0.005;
  for (TimeNs t = 0; t <= tr->t_end_ns(); t += 5'000'000) {
    const Kinematics k = tr->at(t);
    az.push_back(k.a_W.z());
    if (k.v_W.head<2>().norm() > 0.3) {
      zmin = std::min(zmin, k.T_W_B.p.z());
      zmax = std::max(zmax, k.T_W_B.p.z());
    }
  }
  // Power spectrum of the vertical acceleration over 0.3..4 Hz (0.02 Hz steps): the bob is
  // the only vertical motion, so its peak must sit at the step frequency.
  double best_f = 0, best_p = -1;
  for (double f = 0.3; f <= 4.0; f += 0.02) {
    double s = 0, c = 0;
    for (std::size_t i = 0; i < az.size(); ++i) {
      s += az[i] * std::sin(2 * std::numbers::pi * f * dt * static_cast<double>(i));
      c += az[i] * std::cos(2 * std::numbers::pi * f * dt * static_cast<double>(i));
    }
    if (s * s + c * c > best_p) best_p = s * s + c * c, best_f = f;
  }
  MESSAGE("vertical acceleration peak at " << best_f << " Hz; z while walking " << zmin << ".."
                                           << zmax << " m");
  CHECK(std::abs(best_f - p.step_frequency_hz) <= 0.05);
  // One eye height per run: z spans the bob, 2 A peak to peak.
  CHECK((zmax - zmin) > 1.8 * p.bob_amplitude_m);
  CHECK((zmax - zmin) < 2.0 * p.bob_amplitude_m + 1e-9);
}

TEST_CASE("file trajectory: spline through EuRoC V1_01_easy within 1 cm / 0.5 deg") {
  const std::filesystem::path file =
      std::filesystem::path(VIFAULT_SOURCE_DIR) / "data/trajectories/euroc_V1_01_easy_gt.csv";
  const auto poses = read_trajectory(file);
  const auto tr = make_file_trajectory(file);
  double max_dp = 0, max_dr = 0;
  int n = 0;
  for (const auto& sp : poses) {
    if (sp.t_ns < tr->t_begin_ns() + s_to_ns(1.0) || sp.t_ns > tr->t_end_ns() - s_to_ns(1.0))
      continue;
    const Kinematics k = tr->at(sp.t_ns);
    max_dp = std::max(max_dp, (k.T_W_B.p - sp.T.p).norm());
    max_dr = std::max(max_dr, rotation_angle(k.T_W_B.q, sp.T.q));
    ++n;
  }
  MESSAGE("poses " << n << " max position error " << max_dp << " m, rotation " << max_dr / kDeg
                << " deg");
  CHECK(n > 2500);
  CHECK(max_dp < 0.01);
  CHECK(max_dr < 0.5 * kDeg);
  // The recording is a MAV flight: rates and accelerations stay physical after the fit.
  double max_w = 0, max_a = 0;
  for (TimeNs t = tr->t_begin_ns(); t <= tr->t_end_ns(); t += 5'000'000) {
    const Kinematics k = tr->at(t);
    max_w = std::max(max_w, k.omega_B.norm());
    max_a = std::max(max_a, k.a_W.norm());
  }
  MESSAGE("max omega " << max_w << " rad/s, max a " << max_a << " m/s^2");
  CHECK(max_w < 5.0);
  CHECK(max_a < 15.0);
  check_fd(*tr, 1e-6, 1e-2, 1e-6, 1e-1);
}
