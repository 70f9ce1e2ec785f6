// Acceptance of the backend on simulated feature tracks: 20 independent runs of the 60 s
// xr_walk (each its own IMU noise, seed = run, and its own 1 px tracks), start from truth.
// Asserted (bounds from the measured distribution, see kBounds): ATE mean and max over runs,
// RPE 1 s on every run, no divergence, and the NEES mean over runs inside a band set by the
// sampling spread of that mean; with two negative controls that must leave the band: the same
// runs with the filter told 0.6 px (overconfident) and 1.6 px (pessimistic).
//
// The "diag:" case (not registered with CTest) runs the same protocol with overrides for
// experiments and prints one line per run (scripts/acceptance_vio.sh drives it):
//   VIFAULT_ACCEPTANCE_SEEDS=N VIFAULT_ACCEPTANCE_FIRST_SEED=K VIFAULT_ACCEPTANCE_DURATION_S=S
//   VIFAULT_ACCEPTANCE_VARY_IMU=1 (own IMU noise per seed; default: the default sequence, seed 42)
//   VIFAULT_ACCEPTANCE_MSCKF='{...}' VIFAULT_ACCEPTANCE_FEATURES='{...}'
//   VIFAULT_ACCEPTANCE_SIM='{...}' build/tests/vio/test_vio -tc="diag: acceptance*"
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "run_util.hpp"
#include "test_backend_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/io.hpp"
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

struct RunFigures {
  int seed = 0;
  double ate_m = 0.0, rpe1s_m = 0.0;
  app::Nees nees;
  bool diverged = false;
  int alarms = 0;  ///< detection intervals of the fault monitors (fault-free data: none)
};

struct Protocol {
  int n_seeds = 20;
  int first_seed = 1;
  double duration_s = 60.0;
  bool vary_imu = true;
  sim::SimulateConfig sim;
  sim::FeatureSimConfig features;
  bool verbose = false;  ///< one line per run with the track statistics
};

std::vector<RunFigures> run_protocol(const Protocol& p, const vio::MsckfConfig& mc,
                                     const std::string& tag) {
  sim::SimulateConfig sc = p.sim;
  sc.duration_s = p.duration_s;
  sc.trajectory.xr_walk.duration_s = p.duration_s;
  std::vector<RunFigures> out;
  Sequence seq;
  std::vector<StampedPose> ref;
  for (int seed = p.first_seed; seed < p.first_seed + p.n_seeds; ++seed) {
    if (seq.groundtruth.empty() || p.vary_imu) {
      if (p.vary_imu) sc.seed = static_cast<std::uint64_t>(seed);
      seq = sim::simulate_sequence(sc);
      ref.clear();
      for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
    }
    const auto frames =
        sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib,
                               p.features, static_cast<std::uint64_t>(seed))
            .frames;
    const auto run = test::run_tracks(seq, frames, mc, app::InitMode::kTruth);
    const auto ev =
        metrics::evaluate(app::estimate_poses(run.results), ref, metrics::EvalOptions());
    RunFigures f;
    f.seed = seed;
    f.ate_m = ev.ate[0].translation_m.rmse;
    for (const auto& r : ev.rpe)
      if (r.delta.label == "1s") f.rpe1s_m = r.translation_m.rmse;
    f.nees = app::compute_nees(run.results, seq.groundtruth);
    f.diverged = ev.divergence.diverged;
    f.alarms = test::detection_intervals(run.results);
    out.push_back(f);
    // std::cout, not MESSAGE: doctest shows messages only next to a failure (or with -s).
    std::cout << "acceptance: " << tag << " seed " << seed << " ATE_se3_mm " << f.ate_m * 1e3
              << " RPE1s_mm " << f.rpe1s_m * 1e3 << " NEES_pos " << f.nees.position << " NEES_ori "
              << f.nees.orientation << " detection_intervals " << f.alarms;
    if (p.verbose) {
      std::vector<double> t;
      double used = 0, cand = 0, gated = 0, slam = 0;
      for (const auto& r : run.results) {
        t.push_back(r.update_ms);
        used += r.health.n_used;
        cand += r.health.n_candidates;
        gated += r.health.n_gated;
        slam += r.health.n_slam;
      }
      std::sort(t.begin(), t.end());
      const double nf = static_cast<double>(run.results.size());
      std::cout << " median_ms " << t[t.size() / 2] << " per frame: cand " << cand / nf << " used "
                << used / nf << " gated " << gated / nf << " slam " << slam / nf;
    }
    std::cout << std::endl;
  }
  return out;
}

struct Summary {
  double ate_mean = 0.0, ate_max = 0.0, rpe_max = 0.0, nees_pos = 0.0, nees_ori = 0.0;
  bool any_diverged = false;
};

Summary summarize(const std::vector<RunFigures>& runs, const std::string& tag) {
  Summary s;
  for (const auto& r : runs) {
    s.ate_mean += r.ate_m / static_cast<double>(runs.size());
    s.ate_max = std::max(s.ate_max, r.ate_m);
    s.rpe_max = std::max(s.rpe_max, r.rpe1s_m);
    s.nees_pos += r.nees.position / static_cast<double>(runs.size());
    s.nees_ori += r.nees.orientation / static_cast<double>(runs.size());
    s.any_diverged = s.any_diverged || r.diverged;
  }
  std::cout << "acceptance: " << tag << " over " << runs.size() << " runs: ATE mean "
            << s.ate_mean * 1e3 << " max " << s.ate_max * 1e3 << " mm, RPE 1 s max "
            << s.rpe_max * 1e3 << " mm, NEES mean pos " << s.nees_pos << " ori " << s.nees_ori
            << std::endl;
  return s;
}

// Bounds of the CI protocol (20 runs, seeds 1-20, own IMU noise, 60 s, default config), from
// its measured distribution (gcc 12 Release, AVX2): ATE 4.0-12.0 mm, mean 7.12, standard
// deviation of the mean 0.49; RPE 1 s 2.88-3.93 mm, mean 3.50, sd 0.24; NEES over runs: position
// mean 2.78 (per-run sd 1.61, sd of the mean 0.36), orientation 2.91 (sd 1.30, of the mean 0.29).
// The NEES bands are the ideal 3 (3 dof) plus or minus three standard deviations of the mean of
// 20 runs. Measured controls: told 0.6 px, position NEES 15.8, ATE mean 157 mm, RPE 1 s up to
// 48 mm; told 1.6 px, position NEES 1.38 (below the band), ATE mean 7.6 mm. The orientation NEES
// hardly depends on the pixel sigma (3.47 and 2.54 for the controls: the gyro sets the attitude
// error), so the controls are judged on the position band.
constexpr double kAteMeanMax_m = 0.0086;  // mean + 3 sd of the mean
constexpr double kAteMax_m = 0.015;       // mean + 3.6 per-run sd
constexpr double kRpe1sMax_m = 0.0045;    // mean + 4 per-run sd
constexpr double kNeesPosLo = 3.0 - 3 * 0.36, kNeesPosHi = 3.0 + 3 * 0.36;
constexpr double kNeesOriLo = 3.0 - 3 * 0.29, kNeesOriHi = 3.0 + 3 * 0.29;

Json summary_json(const Summary& s, const std::vector<RunFigures>& runs) {
  Json j;
  j["ate_mean_m"] = s.ate_mean;
  j["ate_max_m"] = s.ate_max;
  j["rpe1s_max_m"] = s.rpe_max;
  j["nees_position_mean"] = s.nees_pos;
  j["nees_orientation_mean"] = s.nees_ori;
  j["any_diverged"] = s.any_diverged;
  for (const auto& r : runs)
    j["runs"].push_back({{"seed", r.seed},
                         {"ate_m", r.ate_m},
                         {"rpe1s_m", r.rpe1s_m},
                         {"nees_position", r.nees.position},
                         {"nees_orientation", r.nees.orientation}});
  return j;
}

bool position_in_band(const Summary& s) {
  return s.nees_pos > kNeesPosLo && s.nees_pos < kNeesPosHi;
}

}  // namespace

TEST_CASE("slow: acceptance on simulated tracks: 20 runs of 60 s from truth, with controls") {
  const Protocol p;
  const auto runs = run_protocol(p, vio::MsckfConfig(), "default");
  const Summary s = summarize(runs, "default");
  CHECK(!s.any_diverged);
  // The fault monitors on 20 minutes of fault-free data: no interval.
  int alarms = 0;
  for (const auto& r : runs) alarms += r.alarms;
  CHECK(alarms == 0);
  CHECK(s.ate_mean < kAteMeanMax_m);
  CHECK(s.ate_max < kAteMax_m);
  CHECK(s.rpe_max < kRpe1sMax_m);
  CHECK(s.nees_pos > kNeesPosLo);
  CHECK(s.nees_pos < kNeesPosHi);
  CHECK(s.nees_ori > kNeesOriLo);
  CHECK(s.nees_ori < kNeesOriHi);

  // Negative controls: the same tracks (1 px), the filter told otherwise.
  vio::MsckfConfig over;
  over.sigma_px = 0.6;
  const auto runs_over = run_protocol(p, over, "told_0.6px");
  const Summary so = summarize(runs_over, "told_0.6px");
  CHECK_FALSE(position_in_band(so));
  CHECK(so.ate_mean > kAteMeanMax_m);
  CHECK(so.rpe_max > kRpe1sMax_m);
  vio::MsckfConfig under;
  under.sigma_px = 1.6;
  const auto runs_under = run_protocol(p, under, "told_1.6px");
  const Summary su = summarize(runs_under, "told_1.6px");
  CHECK_FALSE(position_in_band(su));

  // scripts/results.sh collects the figures for docs/results.md.
  if (const char* dir = std::getenv("VIFAULT_RESULTS_DIR")) {
    Json j;
    j["protocol"] = {{"runs", p.n_seeds}, {"first_seed", p.first_seed},
                     {"duration_s", p.duration_s}, {"own_imu_noise", p.vary_imu}};
    j["bounds"] = {{"ate_mean_m", kAteMeanMax_m},         {"ate_max_m", kAteMax_m},
                   {"rpe1s_max_m", kRpe1sMax_m},          {"nees_position", {kNeesPosLo, kNeesPosHi}},
                   {"nees_orientation", {kNeesOriLo, kNeesOriHi}}};
    j["default"] = summary_json(s, runs);
    j["told_0.6px"] = summary_json(so, runs_over);
    j["told_1.6px"] = summary_json(su, runs_under);
    write_text_file(std::filesystem::path(dir) / "acceptance_tracks.json", j.dump(2) + "\n");
  }
}

TEST_CASE("diag: acceptance with overrides from the environment") {
  Protocol p;
  p.n_seeds = static_cast<int>(env_or("VIFAULT_ACCEPTANCE_SEEDS", 10));
  p.first_seed = static_cast<int>(env_or("VIFAULT_ACCEPTANCE_FIRST_SEED", 1));
  p.duration_s = env_or("VIFAULT_ACCEPTANCE_DURATION_S", 60.0);
  const char* vary_env = std::getenv("VIFAULT_ACCEPTANCE_VARY_IMU");
  p.vary_imu = vary_env && std::string(vary_env) == "1";
  if (const char* sim_env = std::getenv("VIFAULT_ACCEPTANCE_SIM"))
    p.sim = sim::parse_simulate_config(parse_json_text(sim_env, "VIFAULT_ACCEPTANCE_SIM"),
                                           "VIFAULT_ACCEPTANCE_SIM");
  p.features = env_config<sim::FeatureSimConfig>("VIFAULT_ACCEPTANCE_FEATURES",
                                                 sim::parse_feature_sim_config);
  p.verbose = true;
  const auto mc = env_config<vio::MsckfConfig>("VIFAULT_ACCEPTANCE_MSCKF", vio::parse_msckf_config);
  const Summary s = summarize(run_protocol(p, mc, "diag"), "diag");
  CHECK(!s.any_diverged);
}
