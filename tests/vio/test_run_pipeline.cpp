// The `vifault run` pipeline in memory (app::run_sequence): config parsing, frontend choice,
// faults on the simulated frontend (dropped cameras, shifted time stamps, IMU faults).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "sequence_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/error.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;

namespace {

// 8 s, xr_walk's own 3 s rest.
const Sequence& short_sequence() {
  static const Sequence seq = test::short_sequence(8.0, 2, 3.0);
  return seq;
}

}  // namespace

TEST_CASE("run config: strict keys for frontend, msckf, feature_sim; round trip") {
  const Json j = Json::parse(R"({"frontend": {"max_features": 150, "detector": "gftt"},
                                 "msckf": {}, "feature_sim": {}})");
  const app::RunConfig c = app::parse_run_config(j, "vio.json");
  CHECK(c.frontend.max_features == 150);
  CHECK(c.frontend.detector == "gftt");
  CHECK(app::to_json(app::parse_run_config(app::to_json(c), "x")) == app::to_json(c));
  CHECK_THROWS_AS(app::parse_run_config(Json::parse(R"({"frontnd": {}})"), "vio.json"),
                  InputError);
  CHECK_THROWS_AS(app::parse_run_config(Json::parse(R"({"frontend": {"max_featurs": 1}})"), "v"),
                  InputError);
  CHECK_THROWS_AS(app::parse_run_config(Json::parse(R"({"frontend": {"max_features": -1}})"), "v"),
                  InputError);
}

TEST_CASE("run config built in code: every problem of the three, named by its key, before any "
          "work") {
  app::RunConfig c;
  CHECK(c.validate().empty());
  c.frontend.max_features = 0;
  c.msckf.sigma_px = -1.0;
  c.feature_sim.target_tracks = 0;
  const auto p = c.validate();
  REQUIRE(p.size() == 3);
  CHECK(p[0].rfind("frontend.max_features", 0) == 0);
  CHECK(p[1].rfind("msckf.sigma_px", 0) == 0);
  CHECK(p[2].rfind("feature_sim.target_tracks", 0) == 0);
  const Sequence seq = test::short_sequence(3.0);
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  try {
    app::run_sequence(seq, c, opt, nullptr, {}, "");
    FAIL("no error");
  } catch (const InputError& e) {
    const std::string m = e.what();
    for (const char* k : {"frontend.max_features", "msckf.sigma_px", "feature_sim.target_tracks"})
      CHECK_MESSAGE(m.find(k) != std::string::npos, m);
    CHECK(m.find('\n') == std::string::npos);
  }
}

TEST_CASE("run: frontend auto picks images only when the sequence has them") {
  Sequence s = short_sequence();
  s.has_images = false;
  using app::FrontendMode;
  CHECK(app::resolve_frontend(FrontendMode::kAuto, s) == FrontendMode::kSimulated);
  CHECK_THROWS_AS(app::resolve_frontend(FrontendMode::kImages, s), InputError);
  s.has_images = true;
  CHECK(app::resolve_frontend(FrontendMode::kAuto, s) == FrontendMode::kImages);
  CHECK(app::resolve_frontend(FrontendMode::kSimulated, s) == FrontendMode::kSimulated);
  // Names are parsed where they come in (--frontend, a campaign file).
  CHECK(app::parse_frontend_mode("auto", "--frontend") == FrontendMode::kAuto);
  CHECK(std::string(app::to_string(FrontendMode::kSimulated)) == "simulated");
  try {
    app::parse_frontend_mode("bogus", "--frontend");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()) == "--frontend 'bogus': expected images, simulated or auto");
  }
}

TEST_CASE("run, simulated frontend: a dropped camera removes its observations; a shifted frame "
          "keeps them at the new time; every nominal frame has a finite pose") {
  const Sequence& seq = short_sequence();
  const std::size_t n = seq.cam0.t_ns.size();
  const faults::FaultPlan plan = faults::parse_fault_plan(Json::parse(R"({"seed": 1, "faults": [
      {"id": "left", "type": "camera_drop", "start": {"frame": 70}, "duration": {"frames": 10},
       "streams": ["cam0"]},
      {"id": "both", "type": "camera_drop", "start": {"frame": 100}, "duration": {"frames": 5}},
      {"id": "late", "type": "camera_time_offset", "start": {"frame": 120},
       "duration": {"frames": 5}, "offset_s": 0.004},
      {"id": "noise", "type": "camera_noise", "start": {"frame": 130}, "duration": {"frames": 5},
       "sigma": 30},
      {"id": "imu", "type": "imu_noise", "start": {"time_s": 5}, "duration": {"samples": 100},
       "factor": 5}]})"),
                                                          "plan");
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  opt.seed = 4;
  const app::RunConfig cfg;
  const app::RunOutput run = app::run_sequence(seq, cfg, opt, &plan);
  REQUIRE(run.results.size() == n);
  CHECK(run.frontend == app::FrontendMode::kSimulated);
  CHECK(run.frontend_stats.empty());
  // The same tracks as the pipeline simulates.
  const auto tracks = sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib,
                                             seq.cam1.calib, cfg.feature_sim, opt.seed);
  auto count = [&](std::size_t i, int cam) {
    int c = 0;
    for (const auto& o : tracks.frames[i].obs) c += o.cam == cam;
    return c;
  };
  for (std::size_t i = 70; i < 80; ++i) {
    CAPTURE(i);
    CHECK(run.results[i].health.n_obs == count(i, 1));
    CHECK(run.results[i].t_ns == seq.cam0.t_ns[i]);
  }
  for (std::size_t i = 100; i < 105; ++i) {
    CHECK(run.results[i].health.n_obs == 0);
    CHECK(run.results[i].health.mode == vio::Mode::kImuOnly);
  }
  for (std::size_t i = 120; i < 125; ++i) {
    CHECK(run.results[i].t_ns == seq.cam0.t_ns[i] + 4'000'000);
    CHECK(run.results[i].health.n_obs == count(i, 0) + count(i, 1));
  }
  // Pixel noise cannot act on simulated tracks: logged, observations unchanged.
  CHECK(run.results[132].health.n_obs == count(132, 0) + count(132, 1));
  CHECK(run.fault_events_csv.find("noise") != std::string::npos);
  CHECK(run.fault_summary.is_object());
  for (const auto& r : run.results) {
    CHECK(r.initialized);
    CHECK(r.state.p_W_B.allFinite());
    CHECK(r.state.q_W_B.coeffs().allFinite());
  }
  // Still accurate after the faults (truth-initialized, 1 px tracks): final error < 10 cm.
  Pose T;
  REQUIRE(sim::pose_at(seq.groundtruth, run.results.back().t_ns, T));
  CHECK((run.results.back().state.p_W_B - T.p).norm() < 0.10);
  // Deterministic, and the health CSV has one row per frame.
  const app::RunOutput again = app::run_sequence(seq, cfg, opt, &plan);
  CHECK(app::estimate_csv(run.results) == app::estimate_csv(again.results));
  CHECK(app::run_health_csv(run) == app::run_health_csv(again));
  CHECK(run.fault_events_csv == again.fault_events_csv);
  const std::string h = app::run_health_csv(run);
  CHECK(static_cast<std::size_t>(std::count(h.begin(), h.end(), '\n')) == n + 1);
  const Json t = app::run_timing_json(run);
  CHECK(t.at("total").at("count").get<std::size_t>() == n);
  CHECK(t.at("total_cpu").at("count").get<std::size_t>() == n);
  // timing.csv: a header and one row per frame, the frame's index first.
  const std::string tc = app::run_timing_csv(run);
  CHECK(tc.rfind("index,t_ns,image_load_ms,", 0) == 0);
  CHECK(static_cast<std::size_t>(std::count(tc.begin(), tc.end(), '\n')) == n + 1);
  CHECK(tc.find("\n" + std::to_string(n - 1) + "," + std::to_string(run.results.back().t_ns) +
                ",") != std::string::npos);
}

TEST_CASE("run: a fault window outside the sequence is an input error") {
  const faults::FaultPlan plan = faults::parse_fault_plan(
      Json::parse(R"({"faults": [{"id": "x", "type": "camera_drop", "start": {"frame": 100000},
                      "duration": {"frames": 3}}]})"),
      "plan");
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  CHECK_THROWS_AS(app::run_sequence(short_sequence(), app::RunConfig(), opt, &plan), InputError);
}
