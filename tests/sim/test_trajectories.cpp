// Trajectory generators: analytic derivatives vs finite differences, xr_walk properties, and
// the spline fit of a recorded EuRoC trajectory.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>

#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/sim/generators.hpp"
#include "vifault/sim/imu_synth.hpp"
#include "vifault/sim/simulate.hpp"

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

namespace {
std::string describe(const SplineFitReport& r);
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
    SplineFitOptions interp;
    interp.method = "interpolate";
    const SplineTrajectory s(poses, interp);
    CHECK(s.knot_dt_ns() == 50'000'000);
    // Jerk of a cubic B-spline jumps at knots by ~ (third difference)/dt^3, small here.
    check_fd(s, 1e-6, 1e-3, 1e-6, 1e-3);
    const SplineTrajectory smooth(poses);
    CHECK(smooth.knot_dt_ns() > 50'000'000);
    check_fd(smooth, 1e-6, 1e-3, 1e-6, 1e-3);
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

TEST_CASE("file trajectory: fit of EuRoC V1_01_easy (20 Hz), smooth and interpolating") {
  const std::filesystem::path file =
      std::filesystem::path(VIFAULT_SOURCE_DIR) / "data/trajectories/euroc_V1_01_easy_gt.csv";
  const auto poses = read_trajectory(file);
  // The smoothing fit (default) keeps within 2 cm / 0.5 deg of a MAV flight sampled at 20 Hz
  // (it takes out what a 1 mm noise level cannot resolve, above about 1.2 Hz); the
  // interpolating fit follows every sample within 1 cm / 0.5 deg.
  SplineFitOptions fit;
  double tol_p = 0.02;
  SUBCASE("smooth") {}
  SUBCASE("interpolate") {
    fit.method = "interpolate";
    tol_p = 0.01;
  }
  const auto tr = make_file_trajectory(file, fit);
  const SplineFitReport& rep = dynamic_cast<const SplineTrajectory&>(*tr).fit_report();
  MESSAGE(describe(rep));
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
  CHECK(max_dp < tol_p);
  CHECK(max_dr < 0.5 * kDeg);
  // The report covers every sample, so it bounds the interior maximum.
  CHECK(rep.samples == poses.size());
  CHECK(rep.max_position_m >= max_dp);
  CHECK(rep.max_rotation_deg >= max_dr / kDeg - 1e-9);
  CHECK(rep.rms_position_m < rep.max_position_m);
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

namespace {

/// Per-axis standard deviation of the accelerometer (and gyro) over [t_from, t_to] of a
/// trajectory, with the default IMU model (noise on) and seed 1; averaged over the axes.
struct RestStd {
  double accel = 0, gyro = 0;
};
RestStd imu_std(const Trajectory& tr, double t_from_s, double t_to_s, bool noise = true) {
  ImuModel m;
  m.white_noise = noise;
  m.bias_walk = false;
  const TimeNs dt = imu_period_ns(m.rate_hz);
  const std::size_t n = static_cast<std::size_t>(s_to_ns(t_to_s) / dt) + 1;
  const ImuSynthesis s = synthesize_imu(tr, m, 1, tr.t_begin_ns(), n, false);
  Vec3 sa = Vec3::Zero(), sa2 = Vec3::Zero(), sg = Vec3::Zero(), sg2 = Vec3::Zero();
  double k = 0;
  for (const ImuSample& x : s.imu) {
    if (x.t_ns < tr.t_begin_ns() + s_to_ns(t_from_s)) continue;
    sa += x.a_B, sa2 += x.a_B.cwiseProduct(x.a_B), sg += x.omega_B,
        sg2 += x.omega_B.cwiseProduct(x.omega_B), k += 1;
  }
  const Vec3 va = sa2 / k - (sa / k).cwiseProduct(sa / k);
  const Vec3 vg = sg2 / k - (sg / k).cwiseProduct(sg / k);
  return {va.cwiseMax(0.0).cwiseSqrt().mean(), vg.cwiseMax(0.0).cwiseSqrt().mean()};
}

/// Every k-th pose.
std::vector<StampedPose> subsample(const std::vector<StampedPose>& in, std::size_t k) {
  std::vector<StampedPose> out;
  for (std::size_t i = 0; i < in.size(); i += k) out.push_back(in[i]);
  return out;
}

std::string describe(const SplineFitReport& r) {
  std::ostringstream o;
  o << r.method << " " << r.samples << " samples at " << r.sample_rate_hz << " Hz, noise "
    << r.position_noise_m * 1e3 << " mm " << r.rotation_noise_deg << " deg, knots "
    << r.knot_spacing_position_s << " / " << r.knot_spacing_rotation_s << " s, corner "
    << r.cutoff_position_hz << " / " << r.cutoff_rotation_hz << " Hz, residual rms "
    << r.rms_position_m * 1e3 << " mm max " << r.max_position_m * 1e3 << " mm, rms "
    << r.rms_rotation_deg << " deg max " << r.max_rotation_deg << " deg, GN iterations "
    << r.rotation_iterations;
  return o.str();
}

}  // namespace

// VIFAULT_DIAG_TRAJ=file VIFAULT_DIAG_REST_S=2.0 [VIFAULT_DIAG_SUB=10] [VIFAULT_DIAG_METHOD=
// smooth|interpolate] [VIFAULT_DIAG_PNOISE=m VIFAULT_DIAG_RNOISE=deg]: the fit report and the
// accelerometer / gyro std over [0.2 s, rest] of a recorded file, at its rate and subsampled.
TEST_CASE("diag: replay of a recorded trajectory, IMU std at rest") {
  const char* f = std::getenv("VIFAULT_DIAG_TRAJ");
  if (f == nullptr) VIFAULT_SKIP("set VIFAULT_DIAG_TRAJ");
  const double rest =
      std::getenv("VIFAULT_DIAG_REST_S") ? std::atof(std::getenv("VIFAULT_DIAG_REST_S")) : 2.0;
  const std::size_t sub =
      std::getenv("VIFAULT_DIAG_SUB") ? std::atoi(std::getenv("VIFAULT_DIAG_SUB")) : 10;
  SplineFitOptions o;
  if (const char* m = std::getenv("VIFAULT_DIAG_METHOD")) o.method = m;
  if (const char* m = std::getenv("VIFAULT_DIAG_PNOISE")) o.position_noise_m = std::atof(m);
  if (const char* m = std::getenv("VIFAULT_DIAG_RNOISE")) o.rotation_noise_deg = std::atof(m);
  const auto poses = read_trajectory(f);
  for (std::size_t k : {std::size_t{1}, sub}) {
    const SplineTrajectory tr(subsample(poses, k), o, f);
    const RestStd s = imu_std(tr, 0.2, rest), s0 = imu_std(tr, 0.2, rest, false);
    MESSAGE("every " << k << ": " << describe(tr.fit_report()) << "\n  rest accel std " << s.accel
                     << " m/s^2 (without IMU noise " << s0.accel << "), gyro std " << s.gyro
                     << " rad/s (" << s0.gyro << ")");
  }
}

namespace {

/// A 20 s xr_walk without head bob (3 s of rest first), sampled every dt_ns, with white
/// position jitter sigma_p [m] per axis and rotation jitter sigma_r [rad] per axis.
std::vector<StampedPose> sampled_walk(TimeNs dt_ns, double sigma_p, double sigma_r,
                                      std::unique_ptr<Trajectory>* truth = nullptr) {
  XrWalkParams p;
  p.duration_s = 21.0;
  p.rest_s = 3.0;
  p.bob_amplitude_m = 0.0;
  p.sway_amplitude_m = 0.0;
  auto tr = make_xr_walk(p);
  Rng rng(5);
  std::vector<StampedPose> out;
  for (TimeNs t = 0; t <= s_to_ns(20.0); t += dt_ns) {
    Pose T = tr->at(t).T_W_B;
    const Vec3 dp(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const Vec3 dr(rng.gaussian(), rng.gaussian(), rng.gaussian());
    out.push_back({t, Pose(T.q * quat_exp(sigma_r * dr), T.p + sigma_p * dp)});
  }
  if (truth != nullptr) *truth = std::move(tr);
  return out;
}

/// RMS over [t_from, t_to] of the difference of two trajectories' ideal IMU (no noise).
RestStd imu_rms_difference(const Trajectory& a, const Trajectory& b, double t_from_s,
                           double t_to_s) {
  ImuModel m;
  m.white_noise = false;
  m.bias_walk = false;
  const std::size_t n = static_cast<std::size_t>(s_to_ns(t_to_s) / imu_period_ns(m.rate_hz)) + 1;
  const ImuSynthesis sa = synthesize_imu(a, m, 1, 0, n, false);
  const ImuSynthesis sb = synthesize_imu(b, m, 1, 0, n, false);
  double ea = 0, eg = 0, k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (sa.imu[i].t_ns < s_to_ns(t_from_s)) continue;
    ea += (sa.imu[i].a_B - sb.imu[i].a_B).squaredNorm() / 3.0;
    eg += (sa.imu[i].omega_B - sb.imu[i].omega_B).squaredNorm() / 3.0;
    k += 1;
  }
  return {std::sqrt(ea / k), std::sqrt(eg / k)};
}

}  // namespace

TEST_CASE("file trajectory: jitter-free samples are reproduced to sub-mm") {
  // At 200 Hz with the default noise levels; at 20 Hz a default 1 mm would smooth the walk's
  // turns by up to 1.5 mm, so there the samples' noise level is declared (0.1 mm, 0.001 deg).
  for (TimeNs dt : {TimeNs{5'000'000}, TimeNs{50'000'000}}) {
    const auto poses = sampled_walk(dt, 0.0, 0.0);
    SplineFitOptions fit;
    if (dt == 50'000'000) fit.position_noise_m = 1e-4, fit.rotation_noise_deg = 0.001;
    const SplineTrajectory tr(poses, fit);
    const SplineFitReport& r = tr.fit_report();
    INFO(describe(r));
    MESSAGE(describe(r));
    CHECK(r.samples == poses.size());
    CHECK(r.max_position_m < 1e-3);
    CHECK(r.max_rotation_deg < 0.1);
    CHECK(tr.t_begin_ns() == poses.front().t_ns);
    CHECK(tr.t_end_ns() == poses.back().t_ns);
  }
}

TEST_CASE("file trajectory: 1 mm jitter at 200 Hz gives a rest accelerometer at the noise model") {
  // Accelerometer white noise of the default model at 200 Hz: density * sqrt(rate).
  const ImuModel m;
  const double model = m.noise.accel_noise_density * std::sqrt(m.rate_hz);
  const auto poses = sampled_walk(5'000'000, 1e-3, 0.005 * kDeg);
  const SplineTrajectory smooth(poses);
  const SplineTrajectory smooth20(subsample(poses, 10));
  SplineFitOptions interp;
  interp.method = "interpolate";
  const SplineTrajectory old(poses, interp);
  const double s200 = imu_std(smooth, 0.5, 2.5).accel, s20 = imu_std(smooth20, 0.5, 2.5).accel;
  const double sold = imu_std(old, 0.5, 2.5).accel;
  MESSAGE("noise model " << model << " m/s^2; rest accel std: smooth 200 Hz " << s200
                         << ", smooth 20 Hz " << s20 << ", interpolate 200 Hz " << sold);
  MESSAGE(describe(smooth.fit_report()));
  MESSAGE(describe(smooth20.fit_report()));
  CHECK(std::abs(s200 / model - 1.0) < 0.2);
  CHECK(std::abs(s20 / model - 1.0) < 0.2);
  // Control: the curve through every sample turns the jitter into acceleration.
  CHECK(sold > 1.2 * model);
  // The residual is the jitter: about sigma * sqrt(3) in 3D, and no more than 5 sigma.
  CHECK(smooth.fit_report().rms_position_m > 0.8e-3 * std::sqrt(3.0));
  CHECK(smooth.fit_report().rms_position_m < 1.2e-3 * std::sqrt(3.0));
  CHECK(smooth.fit_report().max_position_m < 6e-3);
}

TEST_CASE("file trajectory: the same jittered motion at 200 Hz and at 20 Hz gives the same IMU") {
  const ImuModel m;
  const double accel = m.noise.accel_noise_density * std::sqrt(m.rate_hz);
  const double gyro = m.noise.gyro_noise_density * std::sqrt(m.rate_hz);
  std::unique_ptr<Trajectory> truth;
  const auto poses = sampled_walk(5'000'000, 1e-3, 0.005 * kDeg, &truth);
  const SplineTrajectory a(poses), b(subsample(poses, 10));
  SplineFitOptions interp;
  interp.method = "interpolate";
  const SplineTrajectory ia(poses, interp), ib(subsample(poses, 10), interp);
  const RestStd d = imu_rms_difference(a, b, 0.5, 19.5);
  const RestStd da = imu_rms_difference(a, *truth, 0.5, 19.5);
  const RestStd di = imu_rms_difference(ia, ib, 0.5, 19.5);
  MESSAGE("ideal IMU, RMS difference 200 Hz vs 20 Hz fit: accel "
          << d.accel << " m/s^2, gyro " << d.gyro << " rad/s; 200 Hz fit vs truth " << da.accel
          << ", " << da.gyro << "; interpolating fits " << di.accel << ", " << di.gyro
          << " (noise model " << accel << ", " << gyro << ")");
  // The accelerometers agree within one sample's noise; the gyros within what 20 Hz samples of
  // the turns allow, at least twice as well as the curves through every sample (the control).
  CHECK(d.accel < accel);
  CHECK(di.accel > accel);
  CHECK(d.gyro < 0.5 * di.gyro);
}

TEST_CASE("file trajectory: vifault.json reports the fit and its residual") {
  test::TempDir d("fitjson");
  SimulateConfig c;
  c.duration_s = 2.0;
  c.trajectory.type = "file";
  c.trajectory.file =
      (std::filesystem::path(VIFAULT_SOURCE_DIR) / "data/trajectories/euroc_V1_01_easy_gt.csv")
          .string();
  c.trajectory.fit.rotation_noise_deg = 0.01;
  const auto tr = make_trajectory(c);
  const SplineFitReport& r = dynamic_cast<const SplineTrajectory&>(*tr).fit_report();
  write_sequence(d.path, simulate_sequence(c, *tr), c);
  const Json meta = load_json_file(d.path / "vifault.json");
  REQUIRE(meta.contains("trajectory_fit"));
  const Json& f = meta["trajectory_fit"];
  CHECK(f["method"] == "smooth");
  CHECK(f["samples"] == r.samples);
  CHECK(f["rotation_noise_deg"] == doctest::Approx(0.01));
  CHECK(f["rms_position_mm"] == doctest::Approx(r.rms_position_m * 1e3));
  CHECK(f["max_rotation_deg"] == doctest::Approx(r.max_rotation_deg));
  CHECK(meta["config"]["trajectory"]["fit"]["rotation_noise_deg"] == doctest::Approx(0.01));
  // The effective config round-trips, fit options included.
  CHECK(to_json(parse_simulate_config(meta["config"], "meta")).dump() == to_json(c).dump());
}

TEST_CASE("file trajectory: bad fit options name the key") {
  auto error_of = [](const Json& fit) {
    try {
      parse_simulate_config(Json{{"trajectory", {{"fit", fit}}}}, "cfg.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error_of(Json{{"method", "cubic"}}).find("fit.method") != std::string::npos);
  CHECK(error_of(Json{{"position_noise_m", -1.0}}).find("fit.position_noise_m") !=
        std::string::npos);
  CHECK(error_of(Json{{"knot_spacing", 1}}).find("knot_spacing") != std::string::npos);
  CHECK(error_of(Json{{"knot_spacing_s", 0.1}}).empty());
}
