// Acceptance figures of issue 6 (60 s xr_walk, EuRoC IMU noise, 1 px tracks, 10 seeds, start
// from truth). Long: runs only with VIFAULT_ACCEPTANCE=1 and prints one line per seed.
#include <doctest/doctest.h>

#include <cstdlib>

#include "test_backend_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"

using namespace vifault;

TEST_CASE("slow: acceptance over 10 seeds (VIFAULT_ACCEPTANCE=1)") {
  const char* env = std::getenv("VIFAULT_ACCEPTANCE");
  if (!env || std::string(env) != "1") {
    MESSAGE("skipped: set VIFAULT_ACCEPTANCE=1");
    return;
  }
  const Sequence seq = sim::simulate_sequence(sim::SimulateConfig());  // the default 60 s xr_walk
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto frames = sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib,
                                               seq.cam1.calib, sim::FeatureSimConfig(), seed)
                            .frames;
    const auto run = app::run_filter(seq, frames, vio::MsckfConfig(), app::InitMode::kTruth);
    const auto ev = metrics::evaluate(app::estimate_poses(run.results), ref, metrics::EvalOptions());
    const auto nees = app::compute_nees(run.results, seq.groundtruth);
    double rpe1s = 0;
    for (const auto& r : ev.rpe)
      if (r.delta.label == "1s") rpe1s = r.translation_m.rmse;
    std::vector<double> t;
    for (const auto& r : run.results) t.push_back(r.update_ms);
    std::sort(t.begin(), t.end());
    MESSAGE("seed " << seed << " ATE_se3_mm " << ev.ate[0].translation_m.rmse * 1e3 << " RPE1s_mm "
                    << rpe1s * 1e3 << " NEES_pos " << nees.position << " NEES_ori "
                    << nees.orientation << " median_ms " << t[t.size() / 2]);
    CHECK(ev.ate[0].translation_m.rmse < 0.01);
    CHECK(!ev.divergence.diverged);
  }
}
