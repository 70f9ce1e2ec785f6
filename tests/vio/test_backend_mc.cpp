// Consistency over a Monte Carlo of short runs: N xr_walk runs, each with its own IMU noise and
// feature seed, start from truth. The NEES of one short run has few independent samples (its
// position and yaw errors are random walks), so consistency is judged on the average over runs.
// A fast check runs in the suite; the long diagnostic below prints the NEES averaged over runs
// in time bins, split into tilt (world x, y: 2 dof), yaw (world z: 1 dof) and position (3 dof):
//   VIFAULT_MC_RUNS=20 VIFAULT_MC_DURATION_S=12 VIFAULT_MC_BIN_S=1
//   VIFAULT_MC_MSCKF='{...}' build/tests/vio/test_vio -tc="diag: Monte Carlo*"
// ("diag:" cases are diagnostics that print figures; CTest never runs them.)
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "run_util.hpp"
#include "test_backend_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/sim/feature_sim.hpp"

using namespace vifault;

namespace {

struct McResult {
  std::vector<app::Nees> per_run;  ///< whole-run NEES of every run
  double pos = 0.0, ori = 0.0;     ///< their means
  // NEES summed over runs per time bin, and the sample counts.
  std::vector<double> tilt, yaw, pos_bin, count;
};

McResult monte_carlo(int runs, double duration_s, double bin_s, const vio::MsckfConfig& cfg) {
  McResult m;
  const auto n_bins = static_cast<std::size_t>(duration_s / bin_s) + 1;
  m.tilt.assign(n_bins, 0.0);
  m.yaw.assign(n_bins, 0.0);
  m.pos_bin.assign(n_bins, 0.0);
  m.count.assign(n_bins, 0.0);
  for (int k = 0; k < runs; ++k) {
    const auto seed = static_cast<std::uint64_t>(1000 + k);
    const Sequence seq = test::short_sequence(duration_s, seed);
    const auto frames = sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib,
                                               seq.cam1.calib, sim::FeatureSimConfig(), seed)
                            .frames;
    const auto run = test::run_tracks(seq, frames, cfg, app::InitMode::kTruth);
    m.per_run.push_back(app::compute_nees(run.results, seq.groundtruth));
    m.pos += m.per_run.back().position / runs;
    m.ori += m.per_run.back().orientation / runs;
    const TimeNs t0 = seq.groundtruth.front().t_ns;
    for (const auto& r : run.results) {
      if (!r.initialized || r.health.mode == vio::Mode::kRejected) continue;
      Pose T;
      if (!sim::pose_at(seq.groundtruth, r.t_ns, T)) continue;
      const auto b = static_cast<std::size_t>(ns_to_s(r.t_ns - t0) / bin_s);
      if (b >= n_bins) continue;
      const Vec3 dth = quat_log(T.q * r.state.q_W_B.conjugate());
      const Vec3 dp = T.p - r.state.p_W_B;
      const Mat3 Pth = r.P_pose.topLeftCorner<3, 3>();
      const Mat3 Pp = r.P_pose.bottomRightCorner<3, 3>();
      const Eigen::Vector2d e2 = dth.head<2>();
      m.tilt[b] += e2.dot(Pth.topLeftCorner<2, 2>().ldlt().solve(e2));
      m.yaw[b] += dth.z() * dth.z() / Pth(2, 2);
      m.pos_bin[b] += dp.dot(Pp.ldlt().solve(dp));
      m.count[b] += 1.0;
    }
  }
  return m;
}

}  // namespace

TEST_CASE("filter from truth: not overconfident over a Monte Carlo of 12 runs, with a control") {
  // 12 runs of 10 s with the default config; runs under the sanitizers too. Measured (gcc
  // Release): mean NEES position 2.24, orientation 3.24 (clang ASan+UBSan: 3.40 / 3.19); single
  // runs 0.9-7.2. The control, the filter told 0.6 px on 1 px tracks: position 7.39, so the
  // upper bound 4.5 catches overconfidence. Pessimism (told 1.6 px: 1.47 on these short runs)
  // is caught by the 60 s acceptance protocol on 20 runs (vio.acceptance_tracks), whose band is
  // set by the sampling spread of its mean; the lower bound here is loose (short runs give a
  // low mean, and the compilers differ by 1.2).
  const McResult m = monte_carlo(12, 10.0, 10.0, vio::MsckfConfig());
  for (std::size_t k = 0; k < m.per_run.size(); ++k)
    MESSAGE("run " << k << " NEES pos " << m.per_run[k].position << " ori "
                   << m.per_run[k].orientation);
  MESSAGE("mean NEES pos " << m.pos << " ori " << m.ori);
  CHECK(m.pos > 1.2);
  CHECK(m.pos < 4.5);
  CHECK(m.ori > 1.2);
  CHECK(m.ori < 4.5);
  vio::MsckfConfig told_06;
  told_06.sigma_px = 0.6;
  const McResult c = monte_carlo(12, 10.0, 10.0, told_06);
  MESSAGE("control, told 0.6 px: mean NEES pos " << c.pos << " ori " << c.ori);
  CHECK(c.pos > 4.5);
}

TEST_CASE("diag: Monte Carlo NEES over time") {
  auto env_num = [](const char* name, double def) {
    const char* v = std::getenv(name);
    return v ? std::strtod(v, nullptr) : def;
  };
  const int runs = static_cast<int>(env_num("VIFAULT_MC_RUNS", 20));
  const double duration_s = env_num("VIFAULT_MC_DURATION_S", 12.0);
  const double bin_s = env_num("VIFAULT_MC_BIN_S", 1.0);
  REQUIRE(runs > 0);
  REQUIRE(bin_s > 0.0);
  const char* mj = std::getenv("VIFAULT_MC_MSCKF");
  const vio::MsckfConfig cfg =
      mj ? vio::parse_msckf_config(parse_json_text(mj, "VIFAULT_MC_MSCKF"), "VIFAULT_MC_MSCKF")
         : vio::MsckfConfig();
  const McResult m = monte_carlo(runs, duration_s, bin_s, cfg);
  for (std::size_t k = 0; k < m.per_run.size(); ++k)
    std::printf("mc: run %zu NEES pos %.2f ori %.2f\n", k, m.per_run[k].position,
                m.per_run[k].orientation);
  std::printf("mc: %d runs of %.1f s; NEES averaged over runs (ideal tilt 2, yaw 1, pos 3)\n", runs,
              duration_s);
  for (std::size_t b = 0; b < m.count.size(); ++b) {
    if (m.count[b] == 0) continue;
    std::printf("mc: t %5.1f s  tilt %6.2f  yaw %6.2f  pos %6.2f\n", static_cast<double>(b) * bin_s,
                m.tilt[b] / m.count[b], m.yaw[b] / m.count[b], m.pos_bin[b] / m.count[b]);
  }
  std::printf("mc: mean over runs NEES pos %.2f ori %.2f\n", m.pos, m.ori);
}
