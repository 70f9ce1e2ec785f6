#pragma once
// Shared by the filter's run tests: simulated feature tracks for a sequence, the ATE of a
// run against its ground truth and the fault monitors' detection intervals of a run.
#include <cstdint>
#include <string>
#include <vector>

#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/vio/monitor.hpp"

namespace vifault::test {

/// The default feature simulator's tracks at the sequence's camera times.
inline std::vector<FrameObservations> simulated_frames(const Sequence& seq, std::uint64_t seed) {
  return sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib,
                                sim::FeatureSimConfig(), seed)
      .frames;
}

/// `vifault run`'s loop (app::run_sequence, no fault plan) over the given feature tracks.
inline app::RunOutput run_tracks(const Sequence& seq, const std::vector<FrameObservations>& frames,
                                 const vio::MsckfConfig& cfg, app::InitMode init) {
  app::RunConfig rc;
  rc.msckf = cfg;
  app::RunOptions opt;
  opt.init = init;
  opt.tracks = &frames;
  return app::run_sequence(seq, rc, opt, nullptr);
}

/// Translation rmse [m] of the run's poses after an SE(3) alignment to the ground truth.
inline double ate_se3(const std::vector<vio::FrameResult>& res, const Sequence& seq) {
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  const auto ev = metrics::evaluate(app::estimate_poses(res), ref, metrics::EvalOptions());
  return ev.ate.at(0).translation_m.rmse;
}

/// Detection intervals (onset rows of detections.csv) the fault monitors raised over the run's
/// frames that were not rejected, as `vifault run` writes them.
inline int detection_intervals(const std::vector<vio::FrameResult>& res) {
  std::vector<TimeNs> t;
  std::vector<vio::Verdicts> v;
  for (const auto& r : res) {
    if (r.health.mode == vio::Mode::kRejected) continue;
    t.push_back(r.t_ns);
    v.push_back(r.health.verdicts);
  }
  const std::string csv = vio::detections_csv(t, v);
  int n = 0;
  for (auto q = csv.find(",onset,"); q != std::string::npos; q = csv.find(",onset,", q + 1)) ++n;
  return n;
}

}  // namespace vifault::test
