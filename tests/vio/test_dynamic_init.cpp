// Dynamic initialization (visual-inertial alignment): from a start in motion at walking and at
// head-turn speeds it initializes within 1 s with the velocity and gravity right and the run's
// ATE within twice the truth start's; on a start at rest the automatic policy leaves the static
// initializer's run byte for byte; the shifted trajectory of `trajectory.start_s` is the
// original one, later.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <deque>

#include "../../vio/src/msckf/dynamic_init.hpp"
#include "sequence_util.hpp"
#include "run_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/error.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/sim/generators.hpp"

using namespace vifault;

namespace {

struct Moving {
  Sequence seq;
  std::vector<FrameObservations> frames;
  /// An xr_walk sequence that starts start_s into its trajectory (its rest is 2 s), its IMU
  /// on a support vibrating with these RMS values per axis (25 Hz).
  Moving(double start_s, double duration_s, std::uint64_t seed, double vib_accel = 0.0,
         double vib_gyro = 0.0) {
    sim::SimulateConfig cfg = test::short_config(duration_s, seed);
    cfg.trajectory.start_s = start_s;
    cfg.trajectory.seed = seed;  // a different walk per seed
    cfg.imu.vibration.accel_rms = vib_accel;
    cfg.imu.vibration.gyro_rms = vib_gyro;
    seq = sim::simulate_sequence(cfg);
    frames = test::simulated_frames(seq, seed);
  }
};

int first_initialized(const std::vector<vio::FrameResult>& res) {
  for (std::size_t i = 0; i < res.size(); ++i)
    if (res[i].initialized) return static_cast<int>(i);
  return -1;
}

double speed_at_start(const Sequence& seq) { return seq.groundtruth.front().v_W_B.norm(); }

/// The true speed at the first ground-truth sample at or after t_ns.
double speed_at(const Sequence& seq, TimeNs t_ns) {
  for (const GroundTruthState& g : seq.groundtruth)
    if (g.t_ns >= t_ns) return g.v_W_B.norm();
  return seq.groundtruth.back().v_W_B.norm();
}

}  // namespace

TEST_CASE("trajectory.start_s: the same trajectory, start_s later; a start past its end is an "
          "error") {
  sim::SimulateConfig a = test::short_config(4.0, 3);
  sim::SimulateConfig b = a;
  b.trajectory.start_s = 5.0;
  a.duration_s = 9.0;
  const Sequence sa = sim::simulate_sequence(a), sb = sim::simulate_sequence(b);
  // Sample k of b is sample k + 5 s * 200 Hz of a (same times relative to the start).
  const std::size_t off = 1000;
  REQUIRE(sa.groundtruth.size() > off + 100);
  for (std::size_t k : {std::size_t(0), std::size_t(37), std::size_t(400)}) {
    const auto& ga = sa.groundtruth[k + off];
    const auto& gb = sb.groundtruth[k];
    CHECK((ga.T_W_B.p - gb.T_W_B.p).norm() < 1e-12);
    CHECK(rotation_angle(ga.T_W_B.q, gb.T_W_B.q) < 1e-12);
    CHECK((ga.v_W_B - gb.v_W_B).norm() < 1e-12);
  }
  CHECK_THROWS_AS(
      sim::make_time_shifted(sim::make_static(Pose(), 2.0), 5.0), InputError);
}

TEST_CASE("dynamic alignment: velocity, gravity and pose of a moving start from one window") {
  for (double start_s : {4.5, 10.0, 17.0}) {
    CAPTURE(start_s);
    const Moving m(start_s, 3.0, 11);
    const vio::MsckfConfig cfg;
    const vio::Rig rig(m.seq.cam0.calib, m.seq.cam1.calib);
    std::deque<vio::InitFrame> w;
    std::deque<ImuSample> imu(m.seq.imu.begin(), m.seq.imu.end());
    vio::DynamicInitResult r;
    vio::DynamicInitStatus st = vio::DynamicInitStatus::kShortWindow;
    std::size_t k = 0;
    for (; k < m.frames.size() && st != vio::DynamicInitStatus::kOk; ++k) {
      w.push_back(vio::make_init_frame(m.frames[k], rig, vio::init_options(cfg)));
      st = vio::dynamic_initialize(w, imu, rig, vio::init_options(cfg), m.seq.imu_calib, r);
    }
    REQUIRE(st == vio::DynamicInitStatus::kOk);
    // The first window long enough is accepted: dynamic_window_s at 20 Hz, and one frame.
    CHECK(k == static_cast<std::size_t>(std::lround(cfg.dynamic_window_s * 20.0)) + 1);
    CHECK(r.state.t_ns == m.frames[k - 1].t_ns);
    const GroundTruthState* g = nullptr;
    for (const auto& x : m.seq.groundtruth)
      if (x.t_ns == r.state.t_ns) g = &x;
    REQUIRE(g != nullptr);
    // The alignment's world has the first body frame's yaw: compare what it can know. Gravity
    // in the body, the speed, and the velocity in the body frame.
    const Vec3 up_est = r.state.q_W_B.conjugate() * Vec3::UnitZ();
    const Vec3 up_true = g->T_W_B.q.conjugate() * Vec3::UnitZ();
    const double tilt = std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0));
    const Vec3 v_B_est = r.state.q_W_B.conjugate() * r.state.v_W_B;
    const Vec3 v_B_true = g->T_W_B.q.conjugate() * g->v_W_B;
    MESSAGE("start " << start_s << " s: speed " << g->v_W_B.norm() << " m/s, rate "
                     << m.seq.imu[0].omega_B.norm() << " rad/s; tilt error " << tilt
                     << " rad, velocity error " << (v_B_est - v_B_true).norm() << " m/s, "
                     << r.features << " features, rms " << r.residual_rms_px << " px");
    CHECK(tilt < 0.01);
    CHECK((v_B_est - v_B_true).norm() < 0.03);
    CHECK(r.gravity_norm_error < 0.02);
    // The covariance is the fit's: the true errors are within 4 of its sigmas, and the
    // sigmas are not far above the floors (not a guess that hides the fit).
    const double sig_rp = std::sqrt(r.P(0, 0)), sig_v = std::sqrt(r.P(6, 6));
    CHECK(tilt < 4.0 * std::sqrt(2.0) * sig_rp);
    CHECK((v_B_est - v_B_true).norm() < 4.0 * std::sqrt(3.0) * sig_v);
    CHECK(sig_rp < 0.02);
    CHECK(sig_v < 0.05);
  }
}

// The bounds below are the measured figures plus one frame (0.05 s) or about 10 %: every start
// of the first case initializes at 0.8 s with an ATE 1.27-1.53x the truth start's; the wrong
// velocity is flagged lost at 0.45 s and re-initialized 0.8 s later; the blackout is flagged
// 0.3 s into it and recovered at the first frame after it; the vibrating rest starts at 0.8 s,
// 1.30x the truth start's ATE.
TEST_CASE("slow: init auto: a start in motion initializes within 0.85 s, ATE within 1.7x the "
          "truth start's; static never starts") {
  // Walking (start mid-walk) and head-turn starts, over seeds.
  int n = 0;
  for (std::uint64_t seed : {21u, 22u, 23u}) {
    for (double start_s : {6.0, 8.5, 11.0}) {
      CAPTURE(seed);
      CAPTURE(start_s);
      const Moving m(start_s, 15.0, seed);
      const auto truth =
          test::run_tracks(m.seq, m.frames, vio::MsckfConfig(), app::InitMode::kTruth);
      const auto aut = test::run_tracks(m.seq, m.frames, vio::MsckfConfig(), app::InitMode::kAuto);
      const auto stat =
          test::run_tracks(m.seq, m.frames, vio::MsckfConfig(), app::InitMode::kStatic);
      const int first = first_initialized(aut.results);
      REQUIRE(first >= 0);
      const double t_init = ns_to_s(m.frames[static_cast<std::size_t>(first)].t_ns -
                                    m.frames.front().t_ns);
      const double a_truth = test::ate_se3(truth.results, m.seq);
      const double a_auto = test::ate_se3(aut.results, m.seq);
      MESSAGE("seed " << seed << ", start " << start_s << " s at " << speed_at_start(m.seq)
                      << " m/s, " << m.seq.imu.front().omega_B.norm()
                      << " rad/s: initialized at " << t_init << " s, ATE auto " << a_auto
                      << " m, truth " << a_truth << " m; started "
                      << app::initialization_summary(aut.results, app::InitMode::kAuto)["started"]
                      << ", speed then "
                      << speed_at(m.seq, m.frames[static_cast<std::size_t>(first)].t_ns));
      CHECK(t_init <= 0.85 + 1e-9);
      const Json sum = app::initialization_summary(aut.results, app::InitMode::kAuto);
      // The alignment, or rest seen by the cameras where the walk came to a stop in the window
      // (then the true speed at that frame is zero).
      if (sum["started"] == "still")
        CHECK(speed_at(m.seq, m.frames[static_cast<std::size_t>(first)].t_ns) < 0.02);
      else
        CHECK(sum["started"] == "dynamic");
      CHECK(sum["time_to_first_pose_s"].get<double>() == doctest::Approx(t_init));
      CHECK(sum["losses"] == 0);
      CHECK((aut.results[static_cast<std::size_t>(first)].health.flags &
             (vio::kFlagDynamicInit | vio::kFlagStillInit)) != 0);
      CHECK(a_auto <= 1.7 * a_truth);
      CHECK(a_auto < 0.05);
      if (speed_at_start(m.seq) > 0.2) {
        ++n;
        CHECK(first_initialized(stat.results) < 0);  // the control: no rest, no static start
      }
    }
  }
  CHECK(n >= 3);  // at least three of the starts were at walking speed
}

TEST_CASE("init auto on a start at rest: the static initializer's run, byte for byte") {
  const Sequence seq = test::short_sequence(8.0, 6);
  const auto frames = test::simulated_frames(seq, 6);
  const auto stat = test::run_tracks(seq, frames, vio::MsckfConfig(), app::InitMode::kStatic);
  const auto aut = test::run_tracks(seq, frames, vio::MsckfConfig(), app::InitMode::kAuto);
  CHECK(app::run_health_csv(aut) == app::run_health_csv(stat));
  CHECK(app::estimate_csv(aut.results) == app::estimate_csv(stat.results));
  // The alignment alone starts at rest too (stereo gives the scale; v = 0 is no degeneracy).
  const auto dyn = test::run_tracks(seq, frames, vio::MsckfConfig(), app::InitMode::kDynamic);
  const int first = first_initialized(dyn.results);
  REQUIRE(first >= 0);
  CHECK(first <= std::lround(vio::MsckfConfig().dynamic_window_s * 20.0));
  CHECK(test::ate_se3(dyn.results, seq) < 0.05);
}

TEST_CASE("init_policy and the dynamic keys are validated by name") {
  vio::MsckfConfig c;
  c.dynamic_min_features = 2;
  c.dynamic_window_s = 0.0;
  const auto e = c.validate();
  auto has = [&](const char* k) {
    return std::any_of(e.begin(), e.end(),
                       [&](const std::string& s) { return s.find(k) != std::string::npos; });
  };
  CHECK(has("dynamic_min_features"));
  CHECK(has("dynamic_window_s"));
  CHECK_THROWS_AS(app::parse_init_mode("sometimes", "--init"), InputError);
  CHECK(app::parse_init_mode("auto", "--init") == app::InitMode::kAuto);
  CHECK(app::with_init_policy(vio::MsckfConfig(), app::InitMode::kDynamic).init_policy ==
        vio::InitPolicy::kDynamic);
  // An unknown policy is refused where it is read, naming the key and the choices.
  try {
    vio::parse_msckf_config(Json{{"init_policy", "sometimes"}}, "vio.json");
    FAIL("no error");
  } catch (const InputError& err) {
    const std::string m = err.what();
    CHECK(m.find("vio.json") != std::string::npos);
    CHECK(m.find("init_policy") != std::string::npos);
    CHECK(m.find("auto") != std::string::npos);
  }
  CHECK(vio::parse_msckf_config(Json{{"init_policy", "auto"}}, "vio.json").init_policy ==
        vio::InitPolicy::kAuto);
  CHECK(vio::to_json(vio::MsckfConfig()).at("init_policy") == "static");
}

namespace {

struct LossRun {
  std::vector<vio::FrameResult> results;
  int lost = -1;    ///< first frame flagged lost
  int reinit = -1;  ///< first frame flagged re-initialized after it
  int recovered = -1;  ///< first frame flagged recovered after it (vision back, no re-init)
};

/// Our filter with init_policy auto on m, started at the first frame from the truth with
/// `dv` added to its velocity; frames in [blackout_from_s, blackout_to_s) lose every feature.
LossRun run_with_loss(const Moving& m, const Vec3& dv, bool recover, double blackout_from_s = -1,
                      double blackout_to_s = -1) {
  vio::MsckfConfig cfg;
  cfg.init_policy = vio::InitPolicy::kAuto;
  cfg.recover = recover;
  vio::Msckf filter(cfg, m.seq.cam0.calib, m.seq.cam1.calib, m.seq.imu_calib);
  const GroundTruthState& g = m.seq.groundtruth.front();
  vio::ImuState x;
  x.t_ns = g.t_ns;
  x.q_W_B = g.T_W_B.q;
  x.p_W_B = g.T_W_B.p;
  x.v_W_B = g.v_W_B + dv;
  filter.initialize(x);
  LossRun out;
  std::size_t k = 0;
  for (FrameObservations f : m.frames) {
    for (; k < m.seq.imu.size() && m.seq.imu[k].t_ns <= f.t_ns; ++k) filter.add_imu(m.seq.imu[k]);
    const double t = ns_to_s(f.t_ns - m.frames.front().t_ns);
    if (t >= blackout_from_s && t < blackout_to_s) f.obs.clear();
    out.results.push_back(filter.process_frame(f));
    const auto flags = out.results.back().health.flags;
    const int i = static_cast<int>(out.results.size()) - 1;
    if (out.lost < 0 && (flags & vio::kFlagLost)) out.lost = i;
    if (out.lost >= 0 && out.reinit < 0 && (flags & vio::kFlagReinitialized)) out.reinit = i;
    if (out.lost >= 0 && out.recovered < 0 && (flags & vio::kFlagRecovered)) out.recovered = i;
  }
  return out;
}

}  // namespace

TEST_CASE("lost and recovered: a wrong start velocity is detected within 0.5 s and the filter "
          "re-initializes within 0.85 s; without recovery it stays wrong") {
  const Moving m(10.0, 12.0, 31);
  REQUIRE(speed_at_start(m.seq) > 0.2);
  const double dt = 0.05;  // frame period
  const LossRun r = run_with_loss(m, Vec3(0.5, 0.0, 0.0), true);
  REQUIRE(r.lost >= 0);
  REQUIRE(r.reinit >= 0);
  MESSAGE("lost at " << r.lost * dt << " s, re-initialized " << (r.reinit - r.lost) * dt
                     << " s later; ATE " << test::ate_se3(r.results, m.seq) << " m");
  CHECK(r.lost * dt <= 0.5 + 1e-9);
  CHECK((r.reinit - r.lost) * dt <= 0.85 + 1e-9);
  CHECK(r.results[static_cast<std::size_t>(r.lost + 1)].health.mode == vio::Mode::kReinitializing);
  // metrics.json's summary counts it: one loss, one re-initialization, the frames in between.
  const Json sum = app::initialization_summary(r.results, app::InitMode::kTruth);
  CHECK(sum["losses"] == 1);
  CHECK(sum["reinitializations"] == 1);
  CHECK(sum["recoveries"] == 0);
  CHECK(sum["lost_s"].get<double>() == doctest::Approx((r.reinit - r.lost) * dt).epsilon(1e-6));
  CHECK_FALSE(r.results[static_cast<std::size_t>(r.lost + 1)].initialized);
  // Once recovered it stays so, and tracks well: the ATE of the poses from the re-initialization
  // on (it carries on from the lost position, which the wrong velocity had moved).
  int lost_again = 0;
  for (std::size_t i = static_cast<std::size_t>(r.reinit); i < r.results.size(); ++i)
    lost_again += (r.results[i].health.flags & vio::kFlagLost) != 0;
  CHECK(lost_again == 0);
  const std::vector<vio::FrameResult> after(r.results.begin() + r.reinit, r.results.end());
  MESSAGE("ATE from the re-initialization on " << test::ate_se3(after, m.seq) << " m");
  CHECK(test::ate_se3(after, m.seq) < 0.02);
  // The control: the same start without recovery.
  const LossRun c = run_with_loss(m, Vec3(0.5, 0.0, 0.0), false);
  CHECK(c.lost < 0);
  MESSAGE("without recovery: ATE " << test::ate_se3(c.results, m.seq) << " m");
  const std::vector<vio::FrameResult> c_after(c.results.begin() + r.reinit, c.results.end());
  MESSAGE("without recovery, over the same frames: ATE " << test::ate_se3(c_after, m.seq)
                                                          << " m");
  CHECK(test::ate_se3(c_after, m.seq) > 3.0 * test::ate_se3(after, m.seq));
}

TEST_CASE("slow: no false loss: fault-free runs from truth and from a moving start never flag "
          "lost") {
  for (std::uint64_t seed : {41u, 42u}) {
    const Moving m(8.5, 15.0, seed);
    const LossRun r = run_with_loss(m, Vec3::Zero(), true);
    CHECK(r.lost < 0);
    const auto aut = test::run_tracks(m.seq, m.frames, vio::MsckfConfig(), app::InitMode::kAuto);
    for (const auto& x : aut.results) CHECK((x.health.flags & vio::kFlagLost) == 0);
  }
}

TEST_CASE("a 3 s camera blackout while walking: lost within 0.35 s (dead reckoning on the IMU), "
          "recovered within one frame of the images' return") {
  const Moving m(8.5, 15.0, 23);
  const double dt = 0.05, from = 4.0, to = 7.0;
  const LossRun r = run_with_loss(m, Vec3::Zero(), true, from, to);
  REQUIRE(r.lost >= 0);
  const int back = r.recovered >= 0 ? r.recovered : r.reinit;
  REQUIRE(back >= 0);
  MESSAGE("lost " << r.lost * dt - from << " s into the blackout, "
                  << std::string(r.recovered >= 0 ? "recovered " : "re-initialized ")
                  << back * dt - to
                  << " s after it; ATE " << test::ate_se3(r.results, m.seq) << " m");
  CHECK(r.lost * dt >= from);
  CHECK(r.lost * dt - from <= 0.35 + 1e-9);
  CHECK(back * dt >= to);
  CHECK(back * dt - to <= 0.05 + 1e-9);
  // Meanwhile: mode lost, a pose every frame (dead reckoning); after it, visual-inertial again.
  for (int i = r.lost; i < back; ++i) {
    CAPTURE(i);
    CHECK(r.results[static_cast<std::size_t>(i)].health.mode == vio::Mode::kLost);
    CHECK(r.results[static_cast<std::size_t>(i)].initialized);
  }
  int lost_again = 0;
  for (std::size_t i = static_cast<std::size_t>(back) + 1; i < r.results.size(); ++i)
    lost_again += (r.results[i].health.flags & vio::kFlagLost) != 0;
  CHECK(lost_again == 0);
  const Json sum = app::initialization_summary(r.results, app::InitMode::kTruth);
  CHECK(sum["losses"] == 1);
  CHECK(sum["lost_s"].get<double>() == doctest::Approx((back - r.lost) * dt).epsilon(1e-6));
  CHECK(test::ate_se3(r.results, m.seq) < 0.10);
}

TEST_CASE("vibration at rest: the IMU fails the rest test, the cameras see rest; auto starts "
          "within 0.85 s, never while moving") {
  // 0.15 m/s^2 and 0.015 rad/s per axis: 5.3x and 6.2x the rig's white noise per sample.
  const double va = 0.15, vg = 0.015, dt = 0.05;
  const Moving rest(0.0, 12.0, 51, va, vg);  // 2 s of rest, then the walk
  // The control: the static policy never starts (the IMU never looks at rest).
  vio::MsckfConfig st;
  const auto s = test::run_tracks(rest.seq, rest.frames, st, app::InitMode::kStatic);
  CHECK(first_initialized(s.results) < 0);
  const auto a = test::run_tracks(rest.seq, rest.frames, vio::MsckfConfig(), app::InitMode::kAuto);
  const int i0 = first_initialized(a.results);
  REQUIRE(i0 >= 0);
  CHECK((a.results[static_cast<std::size_t>(i0)].health.flags & vio::kFlagStillInit) != 0);
  const auto t = test::run_tracks(rest.seq, rest.frames, vio::MsckfConfig(), app::InitMode::kTruth);
  const double ate_a = test::ate_se3(a.results, rest.seq);
  const double ate_t = test::ate_se3(t.results, rest.seq);
  MESSAGE("vibration at rest: auto started at " << i0 * dt << " s (rest seen by the cameras), ATE "
                                                << ate_a << " m against " << ate_t
                                                << " m from truth");
  CHECK(i0 * dt <= 0.85 + 1e-9);
  CHECK(ate_a <= 1.5 * ate_t);
  for (const auto& r : a.results) CHECK((r.health.flags & vio::kFlagLost) == 0);
  // Moving from the first frame with the same vibration: the tracks move, so no start at
  // rest; the alignment starts it.
  for (const auto& c : {std::pair{8.5, 52u}, std::pair{10.0, 31u}}) {
    CAPTURE(c.first);
    const Moving m(c.first, 6.0, c.second, va, vg);
    REQUIRE(speed_at_start(m.seq) > 0.2);
    const auto r = test::run_tracks(m.seq, m.frames, vio::MsckfConfig(), app::InitMode::kAuto);
    for (const auto& x : r.results) CHECK((x.health.flags & vio::kFlagStillInit) == 0);
    const int k = first_initialized(r.results);
    REQUIRE(k >= 0);
    CHECK((r.results[static_cast<std::size_t>(k)].health.flags & vio::kFlagDynamicInit) != 0);
    MESSAGE("moving with vibration: aligned at " << k * dt << " s, ATE "
                                                 << test::ate_se3(r.results, m.seq) << " m");
    CHECK(test::ate_se3(r.results, m.seq) < 0.05);
  }
}
