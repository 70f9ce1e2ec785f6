#pragma once
// The `vifault run` pipeline as a library call: feature tracks (simulated from the ground
// truth, or later from images) -> MSCKF -> estimate, health, timing, optional evaluation.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/vio/msckf.hpp"

namespace vifault::app {

/// The --vio config file: {"msckf": {...}, "feature_sim": {...}} (both optional, strict).
struct RunConfig {
  vio::MsckfConfig msckf;
  sim::FeatureSimConfig feature_sim;
};
RunConfig parse_run_config(const Json& j, const std::string& source);
RunConfig load_run_config(const std::filesystem::path& file);

enum class InitMode { kStatic, kTruth };

struct RunOptions {
  std::string frontend = "simulated";
  InitMode init = InitMode::kTruth;
  std::uint64_t seed = 1;
  bool eval = false;
};

struct FilterRun {
  std::vector<vio::FrameResult> results;  ///< one per frame, in order
  double propagate_total_ms = 0.0;
};

/// Runs the filter over the sequence's IMU and the given frames (one per nominal camera time).
/// With InitMode::kTruth the initial state is taken from the ground truth at the first frame
/// (InputError if the sequence has none).
FilterRun run_filter(const Sequence& seq, const std::vector<FrameObservations>& frames,
                     const vio::MsckfConfig& cfg, InitMode init);

/// Average NEES of position and orientation against ground truth over the initialized frames.
struct Nees {
  double position = 0.0;
  double orientation = 0.0;
  std::size_t n = 0;
};
Nees compute_nees(const std::vector<vio::FrameResult>& results,
                  const std::vector<GroundTruthState>& gt);

/// The estimate files' content.
std::vector<StampedPose> estimate_poses(const std::vector<vio::FrameResult>& results);
std::string estimate_csv(const std::vector<vio::FrameResult>& results);
std::string health_csv(const std::vector<vio::FrameResult>& results);

/// The whole command: reads SEQ, runs, writes DIR atomically. Returns the exit status.
int run_command(const std::filesystem::path& in, const std::filesystem::path& out,
                const std::filesystem::path& vio_config, const RunOptions& opt, bool force);

}  // namespace vifault::app
