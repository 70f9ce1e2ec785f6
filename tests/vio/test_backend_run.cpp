// End to end on a short simulated xr_walk: accuracy, consistency, determinism, static init and
// every fault fallback (IMU gap, no frames, NaN sample, out-of-order timestamps).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "test_backend_util.hpp"
#include "run_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"

using namespace vifault;

namespace {

struct Fixture {
  Sequence seq;
  std::vector<FrameObservations> frames;
  Fixture(double duration_s, std::uint64_t seed) : seq(test::short_sequence(duration_s, seed)) {
    frames = test::simulated_frames(seq, seed);
  }
};


bool all_finite(const std::vector<vio::FrameResult>& res) {
  for (const auto& r : res)
    if (!r.state.p_W_B.allFinite() || !r.state.q_W_B.coeffs().allFinite() || !r.P_diag.allFinite())
      return false;
  return true;
}

}  // namespace

TEST_CASE("feature simulator: ~200 stereo tracks per frame, stable ids, deterministic") {
  const Fixture fx(6.0, 3);
  REQUIRE(fx.frames.size() == fx.seq.cam0.t_ns.size());
  double n0 = 0, n1 = 0;
  for (const auto& f : fx.frames) {
    for (const auto& o : f.obs) (o.cam == 0 ? n0 : n1) += 1;
  }
  n0 /= fx.frames.size();
  n1 /= fx.frames.size();
  CHECK(n0 > 150);
  CHECK(n0 <= 200);
  CHECK(n1 > 0.6 * n0);
  const auto again = sim::simulate_features(fx.seq.groundtruth, fx.seq.cam0.t_ns,
                                            fx.seq.cam0.calib, fx.seq.cam1.calib,
                                            sim::FeatureSimConfig(), 3);
  REQUIRE(again.frames.size() == fx.frames.size());
  for (std::size_t i = 0; i < fx.frames.size(); ++i) {
    REQUIRE(again.frames[i].obs.size() == fx.frames[i].obs.size());
    for (std::size_t j = 0; j < fx.frames[i].obs.size(); ++j) {
      CHECK(again.frames[i].obs[j].id == fx.frames[i].obs[j].id);
      CHECK(again.frames[i].obs[j].uv == fx.frames[i].obs[j].uv);
    }
  }
}

TEST_CASE("filter from truth: accurate, deterministic") {
  // Consistency: test_backend_mc.cpp (the NEES of one short run is too noisy to judge it).
  const Fixture fx(12.0, 5);
  const vio::MsckfConfig cfg;
  const auto run = test::run_tracks(fx.seq, fx.frames, cfg, app::InitMode::kTruth);
  REQUIRE(run.results.size() == fx.frames.size());
  CHECK(all_finite(run.results));
  const double ate = test::ate_se3(run.results, fx.seq);
  MESSAGE("ATE 12 s: " << ate * 1000 << " mm");
  CHECK(ate < 0.008);
  int used = 0, cand = 0, gated = 0, failed = 0, reproj = 0;
  for (const auto& r : run.results) {
    used += r.health.n_used;
    cand += r.health.n_candidates;
    gated += r.health.n_gated;
    failed += r.health.n_triangulation_failed;
    reproj += r.health.n_reprojection_failed;
  }
  MESSAGE("candidates " << cand << " used " << used << " gated " << gated << " failed " << failed << " reproj " << reproj);
  CHECK(used > 10 * static_cast<int>(run.results.size()));
  const auto run2 = test::run_tracks(fx.seq, fx.frames, cfg, app::InitMode::kTruth);
  CHECK(app::estimate_csv(run.results) == app::estimate_csv(run2.results));
  CHECK(app::run_health_csv(run) == app::run_health_csv(run2));
}

TEST_CASE("static initialization detects rest and aligns gravity") {
  const Fixture fx(8.0, 6);
  const auto run = test::run_tracks(fx.seq, fx.frames, vio::MsckfConfig(), app::InitMode::kStatic);
  REQUIRE(run.results.size() == fx.frames.size());
  int first = -1;
  for (std::size_t i = 0; i < run.results.size(); ++i)
    if (run.results[i].initialized) {
      first = static_cast<int>(i);
      break;
    }
  REQUIRE(first >= 0);
  // The window is 1 s of rest: initialized within ~1.1 s of the start.
  CHECK(first <= 22);
  const auto& r = run.results[static_cast<std::size_t>(first)];
  Pose T;
  REQUIRE(sim::pose_at(fx.seq.groundtruth, r.t_ns, T));
  // Tilt error: angle between the estimated and true body z... compare gravity directions.
  const Vec3 g_est = r.state.q_W_B.conjugate() * Vec3::UnitZ();
  const Vec3 g_true = T.q.conjugate() * Vec3::UnitZ();
  CHECK(std::acos(std::min(1.0, g_est.dot(g_true))) < 0.02);
  CHECK(all_finite(run.results));
  CHECK(test::ate_se3(run.results, fx.seq) < 0.05);
}

TEST_CASE("faults: IMU gap, no frames, NaN sample, out-of-order inputs never break the run") {
  Fixture fx(12.0, 8);
  Sequence& s = fx.seq;
  const TimeNs t0 = s.cam0.t_ns.front();
  auto at = [&](double sec) { return t0 + s_to_ns(sec); };
  // IMU gap of 0.5 s at 4 s.
  std::vector<ImuSample> imu;
  for (const auto& x : s.imu)
    if (x.t_ns < at(4.0) || x.t_ns > at(4.5)) imu.push_back(x);
  // NaN sample and an Inf at 6 s, out-of-order sample at 7 s.
  // (The swap happens once: continuing the loop would carry the sample to the end and past it.)
  bool swapped = false;
  for (std::size_t i = 0; i + 1 < imu.size(); ++i) {
    if (imu[i].t_ns == at(6.0)) imu[i].a_B.x() = std::numeric_limits<double>::quiet_NaN();
    if (imu[i].t_ns == at(6.5)) imu[i].omega_B.y() = std::numeric_limits<double>::infinity();
    if (!swapped && imu[i].t_ns == at(7.0)) {
      std::swap(imu[i], imu[i + 1]);
      swapped = true;
    }
  }
  REQUIRE(swapped);
  s.imu = imu;
  // No camera frames from 8 to 9.5 s; a frame with a stale timestamp at 10 s; NaN pixel at 11 s.
  for (auto& f : fx.frames) {
    if (f.t_ns >= at(8.0) && f.t_ns < at(9.5)) {
      f.obs.clear();
      f.has_left = f.has_right = false;
    }
  }
  std::size_t i10 = 0, i11 = 0;
  for (std::size_t i = 0; i < fx.frames.size(); ++i) {
    if (fx.frames[i].t_ns == at(10.0)) i10 = i;
    if (fx.frames[i].t_ns == at(11.0)) i11 = i;
  }
  REQUIRE(i10 > 0);
  REQUIRE(i11 > 0);
  fx.frames[i10].t_ns = fx.frames[i10 - 2].t_ns;
  fx.frames[i11].obs.at(0).uv.x() = std::numeric_limits<double>::quiet_NaN();
  fx.frames[i11].obs.at(1).cam = 7;

  const auto run = test::run_tracks(s, fx.frames, vio::MsckfConfig(), app::InitMode::kTruth);
  REQUIRE(run.results.size() == fx.frames.size());
  CHECK(all_finite(run.results));
  std::uint32_t flags = 0;
  bool fallback = false, imu_only = false, rejected = false;
  for (const auto& r : run.results) {
    flags |= r.health.flags;
    fallback |= r.health.mode == vio::Mode::kImuFallback;
    imu_only |= r.health.mode == vio::Mode::kImuOnly;
    rejected |= r.health.mode == vio::Mode::kRejected;
  }
  CHECK((flags & vio::kFlagImuGap) != 0);
  CHECK((flags & vio::kFlagImuNonFinite) != 0);
  CHECK((flags & vio::kFlagImuOutOfOrder) != 0);
  CHECK((flags & vio::kFlagFrameOutOfOrder) != 0);
  CHECK((flags & vio::kFlagObsNonFinite) != 0);
  CHECK(fallback);
  CHECK(imu_only);
  CHECK(rejected);
  // The gap degrades but vision recovers: centimetre-level, not divergence.
  const double ate = test::ate_se3(run.results, s);
  MESSAGE("ATE with faults: " << ate * 1000 << " mm");
  CHECK(ate < 0.10);
}

TEST_CASE("no IMU at all and garbage frames: still a pose per frame, no crash") {
  Fixture fx(3.0, 9);
  fx.seq.imu.clear();
  for (auto& f : fx.frames)
    for (auto& o : f.obs) o.uv *= 1e12;
  const auto run = test::run_tracks(fx.seq, fx.frames, vio::MsckfConfig(), app::InitMode::kTruth);
  CHECK(run.results.size() == fx.frames.size());
  CHECK(all_finite(run.results));
  // Static init with no IMU never initializes but answers every frame.
  const auto run2 = test::run_tracks(fx.seq, fx.frames, vio::MsckfConfig(), app::InitMode::kStatic);
  CHECK(run2.results.size() == fx.frames.size());
  CHECK(!run2.results.back().initialized);
}
