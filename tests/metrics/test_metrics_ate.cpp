#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "metrics_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;
using vifault::test::make_trajectory;
using vifault::test::transformed;

namespace {
EvalOptions opts_with(std::vector<std::string> align) {
  EvalOptions o;
  o.align = std::move(align);
  return o;
}
const Pose kMove(quat_exp(Vec3(0.4, -0.3, 1.1)), Vec3(3.0, -2.0, 0.7));
}  // namespace

TEST_CASE("stats: rmse, mean, median, population std, min, max; non-finite skipped") {
  const Stats s = compute_stats({4.0, 1.0, std::nan(""), 3.0, 2.0});
  CHECK(s.count == 4);
  CHECK(s.mean == doctest::Approx(2.5).epsilon(1e-15));
  CHECK(s.median == doctest::Approx(2.5).epsilon(1e-15));
  CHECK(s.rmse == doctest::Approx(std::sqrt(7.5)).epsilon(1e-15));
  CHECK(s.std == doctest::Approx(std::sqrt(1.25)).epsilon(1e-15));
  CHECK(s.min == 1.0);
  CHECK(s.max == 4.0);
  CHECK(compute_stats({5.0, 1.0, 3.0}).median == 3.0);
  const Stats e = compute_stats({});
  CHECK(e.count == 0);
  CHECK(std::isnan(e.mean));
}

TEST_CASE("umeyama: recovers a known similarity and never returns a reflection") {
  Rng rng(11);
  std::vector<Vec3> a, b, mirrored;
  const Mat3 R = so3_exp(Vec3(0.3, -1.2, 0.8));
  const Vec3 t(1.0, 2.0, -3.0);
  const double s = 1.7;
  for (int i = 0; i < 50; ++i) {
    a.emplace_back(rng.gaussian(), rng.gaussian(), rng.gaussian());
    b.push_back(s * R * a.back() + t);
    mirrored.push_back(Vec3(-a.back().x(), a.back().y(), a.back().z()));
  }
  const Alignment al = umeyama(a, b, true);
  CHECK((al.R - R).norm() < 1e-12);
  CHECK(al.scale == doctest::Approx(s).epsilon(1e-12));
  CHECK((al.t - t).norm() < 1e-12);
  const Alignment m = umeyama(a, mirrored, false);
  CHECK(m.R.determinant() == doctest::Approx(1.0).epsilon(1e-12));
  CHECK_THROWS_AS(umeyama({a[0], a[1]}, {b[0], b[1]}, false), InputError);
  CHECK_THROWS_AS(umeyama(std::vector<Vec3>(5, a[0]), std::vector<Vec3>(5, b[0]), true), InputError);
}

TEST_CASE("ATE: a rigidly moved copy scores 0 after se3, the motion itself with none") {
  const auto ref = make_trajectory(600, 20.0);
  const auto est = transformed(ref, kMove.inverse());  // estimate in its own world frame
  const Evaluation ev = evaluate(est, ref, opts_with({"se3", "none"}));
  CHECK(ev.association.matched == 600);
  CHECK(ev.ate[0].translation_m.max < 1e-9);
  CHECK(ev.ate[0].rotation_deg.max < 1e-6);
  CHECK(ev.ate[0].translation_m.count == 600);
  // Without alignment the rotation error is exactly the world-frame rotation.
  const double angle_deg = quat_log(kMove.q).norm() * 180.0 / std::numbers::pi;
  CHECK(ev.ate[1].rotation_deg.mean == doctest::Approx(angle_deg).epsilon(1e-9));
  CHECK(ev.ate[1].translation_m.mean > 0.5);
}

TEST_CASE("ATE: sim3 recovers the scale of a scaled copy and scores 0") {
  const auto ref = make_trajectory(400, 20.0);
  auto est = transformed(ref, kMove);
  const double s_true = 0.8;  // ref = s * est  ->  est positions are ref / s
  for (auto& sp : est) sp.T.p /= s_true;
  const Evaluation ev = evaluate(est, ref, opts_with({"sim3", "se3"}));
  CHECK(ev.ate[0].alignment.scale == doctest::Approx(s_true).epsilon(1e-10));
  CHECK(ev.ate[0].translation_m.max < 1e-9);
  CHECK(ev.ate[0].rotation_deg.max < 1e-6);
  CHECK(ev.ate[1].translation_m.rmse > 0.05);  // se3 cannot absorb the scale
}

TEST_CASE("ATE: posyaw absorbs a yaw + translation but not a tilt") {
  const auto ref = make_trajectory(400, 20.0);
  const Pose yaw(quat_exp(Vec3(0.0, 0.0, 2.3)), Vec3(1.0, -4.0, 0.5));
  const Evaluation ey = evaluate(transformed(ref, yaw), ref, opts_with({"posyaw"}));
  CHECK(ey.ate[0].translation_m.max < 1e-9);
  CHECK(ey.ate[0].rotation_deg.max < 1e-6);
  const Pose tilt(quat_exp(Vec3(0.1, 0.0, 0.0)), Vec3::Zero());
  const Evaluation et = evaluate(transformed(ref, tilt), ref, opts_with({"posyaw", "se3"}));
  // A 0.1 rad tilt about x moves points ~1.5 m from the x axis by ~0.15 m; yaw cannot undo it.
  CHECK(et.ate[0].translation_m.rmse > 0.03);
  CHECK(et.ate[0].rotation_deg.mean > 5.0);
  CHECK(et.ate[1].translation_m.max < 1e-9);
}

TEST_CASE("ATE: isotropic Gaussian noise of sigma gives mean error sigma*sqrt(8/pi)") {
  const std::size_t n = 20000;
  const double sigma = 0.05;
  const auto ref = make_trajectory(n, 20.0);
  auto est = ref;
  Rng rng = Rng::stream(7, "metrics.test.noise");
  for (auto& sp : est) sp.T.p += sigma * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
  const Evaluation ev = evaluate(est, ref, opts_with({"none", "se3"}));
  // Maxwell distribution: mean sigma*sqrt(8/pi), sd sigma*sqrt(3 - 8/pi); 4 standard errors.
  const double se = sigma * std::sqrt(3.0 - 8.0 / std::numbers::pi) / std::sqrt(double(n));
  CHECK(std::abs(ev.ate[0].translation_m.mean - sigma * std::sqrt(8.0 / std::numbers::pi)) < 4 * se);
  // rmse^2 estimates 3 sigma^2 with sd sqrt(6) sigma^2 / sqrt(n).
  const double se_ms = std::sqrt(6.0) * sigma * sigma / std::sqrt(double(n));
  CHECK(std::abs(ev.ate[0].translation_m.rmse * ev.ate[0].translation_m.rmse - 3 * sigma * sigma) <
        4 * se_ms);
  // Fitting se3 on 20000 poses removes almost nothing from the noise.
  CHECK(ev.ate[1].translation_m.mean == doctest::Approx(ev.ate[0].translation_m.mean).epsilon(2e-3));
}

TEST_CASE("ATE: alignment fitted on the first N or a time window, scored on all") {
  const auto ref = make_trajectory(400, 20.0);  // 20 s
  auto est = transformed(ref, kMove);
  for (std::size_t i = 200; i < est.size(); ++i) est[i].T.p += Vec3(0.0, 0.0, 0.3);  // a jump at 10 s
  EvalOptions o = opts_with({"se3"});
  o.align_fit.mode = metrics::AlignFit::Mode::kFirstN;
  o.align_fit.first_n = 100;
  Evaluation ev = evaluate(est, ref, o);
  CHECK(ev.ate[0].alignment.n_fit == 100);
  for (std::size_t i = 0; i < 200; ++i) CHECK(ev.ate[0].errors.translation_m[i] < 1e-9);
  for (std::size_t i = 200; i < 400; ++i)
    CHECK(ev.ate[0].errors.translation_m[i] == doctest::Approx(0.3).epsilon(1e-9));
  o.align_fit.mode = metrics::AlignFit::Mode::kWindow;
  o.align_fit.t0_s = 12.0;
  o.align_fit.t1_s = 18.0;
  ev = evaluate(est, ref, o);
  CHECK(ev.ate[0].alignment.n_fit == 121);  // 12.00 .. 18.00 s at 20 Hz
  CHECK(ev.ate[0].errors.translation_m[300] < 1e-9);
  CHECK(ev.ate[0].errors.translation_m[50] == doctest::Approx(0.3).epsilon(1e-9));
  o.align_fit.t0_s = 100.0;
  o.align_fit.t1_s = 101.0;
  CHECK_THROWS_AS(evaluate(est, ref, o), InputError);  // no pose to fit on
}

TEST_CASE("NaN estimate poses are flagged as divergence and never averaged in") {
  const auto ref = make_trajectory(200, 20.0);
  auto est = ref;
  for (auto& sp : est) sp.T.p.x() += 0.1;
  for (std::size_t i : {50, 51, 52, 120, 199}) est[i].T.p.y() = std::nan("");
  est[60].T.q = Quat(std::nan(""), 0, 0, 0);
  const Evaluation ev = evaluate(est, ref, opts_with({"none"}));
  CHECK(ev.association.matched == 200);
  CHECK(ev.association.nonfinite == 6);
  CHECK(ev.divergence.diverged);
  CHECK(ev.divergence.nonfinite_poses == 6);
  CHECK(ev.divergence.first_nonfinite_t_s == doctest::Approx(2.5));
  CHECK(ev.ate[0].translation_m.count == 194);
  CHECK(ev.ate[0].translation_m.mean == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(ev.ate[0].translation_m.max == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(std::isnan(ev.ate[0].errors.translation_m[50]));
  for (const auto& r : ev.rpe) CHECK(std::isfinite(r.translation_m.mean));
  const Json j = to_json(ev);
  CHECK(j["divergence"]["diverged"].get<bool>());
  CHECK(j.dump().find("NaN") == std::string::npos);
  // A finite but runaway estimate trips the error threshold instead.
  auto far = ref;
  for (std::size_t i = 150; i < far.size(); ++i) far[i].T.p.z() += 12.0;
  const Evaluation ef = evaluate(far, ref, opts_with({"none"}));
  CHECK(ef.divergence.diverged);
  CHECK(ef.divergence.nonfinite_poses == 0);
  CHECK(ef.divergence.first_exceed_t_s == doctest::Approx(7.5));
  CHECK_FALSE(evaluate(ref, ref, opts_with({"none"})).divergence.diverged);
}

TEST_CASE("TUM (x y z w) and EuRoC (w x y z) quaternion orders are not mixed up") {
  test::TempDir dir("metrics_quat");
  const auto traj = make_trajectory(100, 20.0);
  write_tum(dir.path / "est.txt", traj);
  std::vector<GroundTruthState> gt(traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    gt[i].t_ns = traj[i].t_ns;
    gt[i].T_W_B = traj[i].T;
  }
  write_groundtruth_csv(dir.path / "gt.csv", gt);
  const auto est = read_trajectory(dir.path / "est.txt");
  const auto ref = read_trajectory(dir.path / "gt.csv");
  const Evaluation ev = evaluate(est, ref, opts_with({"none"}));
  CHECK(ev.ate[0].rotation_deg.max < 1e-5);  // 9-digit files
  CHECK(ev.ate[0].translation_m.max < 1e-8);
  // A TUM file written in EuRoC order (w first) must show up as a large rotation error.
  {
    std::ofstream f(dir.path / "swapped.txt");
    f.precision(12);
    for (const auto& sp : traj)
      f << ns_to_s(sp.t_ns - traj[0].t_ns) + 1403715273.0 << ' ' << sp.T.p.x() << ' ' << sp.T.p.y()
        << ' ' << sp.T.p.z() << ' ' << sp.T.q.w() << ' ' << sp.T.q.x() << ' ' << sp.T.q.y() << ' '
        << sp.T.q.z() << '\n';
  }
  const auto swapped = read_trajectory(dir.path / "swapped.txt");
  const Evaluation es = evaluate(swapped, ref, opts_with({"none"}));
  CHECK(es.association.matched == 100);
  CHECK(es.ate[0].rotation_deg.mean > 20.0);
}
