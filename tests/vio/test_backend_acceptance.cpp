// Acceptance figures of issue 6 (60 s xr_walk, EuRoC IMU noise, 1 px tracks, 10 seeds, start
// from truth). Long: runs only with VIFAULT_ACCEPTANCE=1 and prints one line per seed.
// Faster iteration variant: VIFAULT_ACCEPTANCE_SEEDS=3 VIFAULT_ACCEPTANCE_DURATION_S=30
// (the limits are only asserted on the full 60 s run); held-out seeds:
// VIFAULT_ACCEPTANCE_FIRST_SEED=11 runs seeds 11..20. Experiments without rebuilding:
// VIFAULT_ACCEPTANCE_MSCKF='{"max_clones": 15}', VIFAULT_ACCEPTANCE_FEATURES='{...}' (JSON
// objects parsed strictly like the config files). VIFAULT_ACCEPTANCE_VARY_IMU=1 draws the IMU
// noise with the seed too (sequence seed = seed; by default every seed shares the default
// sequence, seed 42); VIFAULT_ACCEPTANCE_SIM='{...}' replaces the simulation config (as
// `vifault simulate --config`).
#include <doctest/doctest.h>

#include <cstdlib>
#include <iostream>
#include <set>
#include <string>

#include "test_backend_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"

using namespace vifault;

namespace {

double env_or(const char* name, double def) {
  const char* v = std::getenv(name);
  return v ? std::strtod(v, nullptr) : def;
}

template <class Config, class Parse>
Config env_config(const char* name, Parse parse) {
  const char* v = std::getenv(name);
  if (!v) return Config();
  return parse(parse_json_text(v, name), name);
}

}  // namespace

TEST_CASE("slow: acceptance over 10 seeds (VIFAULT_ACCEPTANCE=1)") {
  const char* env = std::getenv("VIFAULT_ACCEPTANCE");
  if (!env || std::string(env) != "1") {
    MESSAGE("skipped: set VIFAULT_ACCEPTANCE=1");
    return;
  }
  const int n_seeds = static_cast<int>(env_or("VIFAULT_ACCEPTANCE_SEEDS", 10));
  const int first_seed = static_cast<int>(env_or("VIFAULT_ACCEPTANCE_FIRST_SEED", 1));
  const double duration_s = env_or("VIFAULT_ACCEPTANCE_DURATION_S", 60.0);
  const bool full = duration_s == 60.0;
  const char* vary_env = std::getenv("VIFAULT_ACCEPTANCE_VARY_IMU");
  const bool vary_imu = vary_env && std::string(vary_env) == "1";
  const char* sim_env = std::getenv("VIFAULT_ACCEPTANCE_SIM");
  // the default 60 s xr_walk unless replaced
  sim::SimulateConfig sc =
      sim_env ? sim::SimulateConfig::from_json(parse_json_text(sim_env, "VIFAULT_ACCEPTANCE_SIM"),
                                               "VIFAULT_ACCEPTANCE_SIM")
              : sim::SimulateConfig();
  if (!full) {
    sc.duration_s = duration_s;
    sc.trajectory.xr_walk.duration_s = duration_s;
  }
  const auto mc = env_config<vio::MsckfConfig>("VIFAULT_ACCEPTANCE_MSCKF", vio::parse_msckf_config);
  const auto fc = env_config<sim::FeatureSimConfig>("VIFAULT_ACCEPTANCE_FEATURES",
                                                    sim::parse_feature_sim_config);
  double sum_ate = 0.0;
  Sequence seq;
  std::vector<StampedPose> ref;
  for (int seed = first_seed; seed < first_seed + n_seeds; ++seed) {
    if (seq.groundtruth.empty() || vary_imu) {
      if (vary_imu) sc.seed = static_cast<std::uint64_t>(seed);
      seq = sim::simulate_sequence(sc);
      ref.clear();
      for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
    }
    const auto frames = sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib,
                                               seq.cam1.calib, fc, static_cast<std::uint64_t>(seed))
                            .frames;
    // left-camera track statistics: fraction of tracks of one frame missing in the next
    double continued = 0, ended = 0;
    for (std::size_t k = 1; k < frames.size(); ++k) {
      std::set<std::uint64_t> now;
      for (const auto& o : frames[k].obs)
        if (o.cam == 0) now.insert(o.id);
      for (const auto& o : frames[k - 1].obs)
        if (o.cam == 0) (now.count(o.id) ? continued : ended) += 1;
    }
    const auto run = app::run_filter(seq, frames, mc, app::InitMode::kTruth);
    const auto ev =
        metrics::evaluate(app::estimate_poses(run.results), ref, metrics::EvalOptions());
    const auto nees = app::compute_nees(run.results, seq.groundtruth);
    double rpe1s = 0;
    for (const auto& r : ev.rpe)
      if (r.delta.label == "1s") rpe1s = r.translation_m.rmse;
    std::vector<double> t;
    double used = 0, cand = 0, tri = 0, gated = 0, reproj = 0, slam = 0, slam_new = 0,
           slam_gated = 0;
    for (const auto& r : run.results) {
      t.push_back(r.update_ms);
      used += r.health.n_used;
      cand += r.health.n_candidates;
      tri += r.health.n_triangulation_failed;
      gated += r.health.n_gated;
      reproj += r.health.n_reprojection_failed;
      slam += r.health.n_slam;
      slam_new += r.health.n_slam_new;
      slam_gated += r.health.n_slam_gated;
    }
    const double nf = static_cast<double>(run.results.size());
    std::sort(t.begin(), t.end());
    sum_ate += ev.ate[0].translation_m.rmse;
    // std::cout, not MESSAGE: doctest shows messages only next to a failure (or with -s).
    std::cout << "acceptance: seed " << seed << " ATE_se3_mm " << ev.ate[0].translation_m.rmse * 1e3
              << " RPE1s_mm " << rpe1s * 1e3 << " NEES_pos " << nees.position << " NEES_ori "
              << nees.orientation << " median_ms " << t[t.size() / 2] << " per frame: cand "
              << cand / nf << " used " << used / nf << " tri_fail " << tri / nf << " reproj "
              << reproj / nf << " gated " << gated / nf << " slam " << slam / nf << " slam_new "
              << slam_new / nf << " slam_gated " << slam_gated / nf << " track_loss_per_frame "
              << ended / (ended + continued) << std::endl;
    if (full) {
      CHECK(ev.ate[0].translation_m.rmse < 0.01);
      CHECK(rpe1s < 0.005);
      CHECK(nees.position > 1.5);
      CHECK(nees.position < 6.0);
      CHECK(nees.orientation > 1.5);
      CHECK(nees.orientation < 6.0);
    }
    CHECK(!ev.divergence.diverged);
  }
  std::cout << "acceptance: mean ATE_se3_mm " << sum_ate / n_seeds * 1e3 << std::endl;
}
