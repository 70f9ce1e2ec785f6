#pragma once
// Shared by the filter's run tests: simulated feature tracks for a sequence and the ATE of a
// run against its ground truth.
#include <cstdint>
#include <vector>

#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/sim/feature_sim.hpp"

namespace vifault::test {

/// The default feature simulator's tracks at the sequence's camera times.
inline std::vector<FrameObservations> simulated_frames(const Sequence& seq, std::uint64_t seed) {
  return sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib,
                                sim::FeatureSimConfig(), seed)
      .frames;
}

/// Translation rmse [m] of the run's poses after an SE(3) alignment to the ground truth.
inline double ate_se3(const std::vector<vio::FrameResult>& res, const Sequence& seq) {
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  const auto ev = metrics::evaluate(app::estimate_poses(res), ref, metrics::EvalOptions());
  return ev.ate.at(0).translation_m.rmse;
}

}  // namespace vifault::test
