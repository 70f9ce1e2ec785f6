#pragma once
// The `vifault run` pipeline as a library call: sequence (+ optional fault plan) -> feature
// tracks (tracked in the images, or simulated from the ground truth) -> MSCKF -> estimate,
// health, timing, optional evaluation. See docs/vio.md, "Outputs of vifault run".
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/app/estimator.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/vio/frontend.hpp"
#include "vifault/vio/msckf.hpp"

namespace vifault::app {

/// The --vio config file: {"frontend": {...}, "msckf": {...}, "feature_sim": {...}} (each
/// optional, keys as vio::FrontendConfig, vio::MsckfConfig, sim::FeatureSimConfig; strict).
struct RunConfig {
  vio::FrontendConfig frontend;
  vio::MsckfConfig msckf;
  sim::FeatureSimConfig feature_sim;

  /// Every problem of the three, prefixed by its key ("msckf.sigma_px must be > 0 px").
  std::vector<std::string> validate() const;
};
RunConfig parse_run_config(const Json& j, const std::string& source);
/// The clone window for a camera rate: 13 clones at 20 Hz (0.65 s), the same time at other
/// rates (round(13 rate / 20), within [3, 40]). On the 1 kHz headset rig rendered over 20 s,
/// 13 clones at 30 and 40 Hz gave 18.7 and 18.9 mm ATE, 20 and 26 clones 10.6 and 8.6 mm.
int clones_for_rate(double camera_rate_hz);
/// `c` with the clone window of the sequence's camera rate unless its msckf config gave
/// max_clones (the 20 Hz default is left as it is).
RunConfig for_sequence(RunConfig c, const Sequence& seq);
RunConfig load_run_config(const std::filesystem::path& file);
Json to_json(const RunConfig& c);

/// How the filter starts: from rest, by the visual-inertial alignment, whichever applies
/// first (auto), or from the ground truth (vio::MsckfConfig::init_policy for the first three).
enum class InitMode { kStatic, kTruth, kAuto, kDynamic };
std::string to_string(InitMode m);
/// "static", "truth", "auto" or "dynamic"; InputError naming `source` otherwise.
InitMode parse_init_mode(const std::string& s, const std::string& source);
/// The filter's config with the init_policy of `m` (kTruth leaves it as it is).
vio::MsckfConfig with_init_policy(vio::MsckfConfig cfg, InitMode m);

struct RunOptions {
  /// "images", "simulated", or "auto" (= "images" when the sequence has images).
  FrontendMode frontend = FrontendMode::kAuto;
  InitMode init = InitMode::kTruth;
  std::uint64_t seed = 1;        ///< seed of the simulated feature tracks
  bool eval = false;
  bool gyro_prior = true;        ///< images: predict KLT with the gyro-integrated rotation
  std::filesystem::path faults;  ///< fault plan JSON (empty: none)
  /// Decoded images of the sequence (core/frame_store.hpp) instead of its PNGs (empty: PNGs).
  std::filesystem::path frame_store;
  /// Overrides msckf.resilience.mitigation of the --vio config ("on" / "off"; empty: keep).
  std::string resilience;
  /// Feature tracks given by the caller, one per frame, instead of tracks tracked in the images
  /// or simulated from the ground truth: the same loop (faults, filter, timing) over a study's
  /// or a test's own frames. Each frame's time and index come from its tracks (so a frame may
  /// carry a wrong time on purpose). Not owned; null: the frontend decides.
  const std::vector<FrameObservations>* tracks = nullptr;
};

/// Starts the filter from the ground truth at t_ns (InputError if the sequence has none or it
/// does not cover t_ns).
void initialize_from_truth(vio::Msckf& filter, const Sequence& seq, TimeNs t_ns);

/// How the run started and how long it was lost (metrics.json "initialization"): the mode,
/// the initializer that started it (static, still, dynamic, truth or none), the time from the first
/// frame to the first pose, the losses (health flag kFlagLost), the re-initializations and the
/// time spent lost (from each loss to the re-initialization after it, or the end).
Json initialization_summary(const std::vector<vio::FrameResult>& results, InitMode init);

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

/// Camera `cam`'s image of nominal frame i (CV_8UC1). Default: Sequence::load_image.
using ImageLoader = std::function<cv::Mat(int cam, std::size_t i)>;

/// Wall time of each stage, one entry per nominal camera frame [ms]; `processing_cpu` is the
/// thread's CPU time over frontend + backend (wall minus what the scheduler took away).
struct StageTimes {
  std::vector<double> image_load, faults, frontend, backend, processing_cpu;
};

/// Everything a run produced, in memory (run_command writes it to files).
struct RunOutput {
  FrontendMode frontend = FrontendMode::kImages;  ///< resolved: images or simulated
  std::vector<vio::FrameResult> results;         ///< one per nominal camera frame, in order
  std::vector<vio::FrontendStats> frontend_stats;  ///< images only, one per frame
  bool has_faults = false;
  faults::FaultPlan plan;        ///< the parsed plan (when has_faults)
  std::string fault_events_csv;  ///< FaultInjector::events_csv()
  Json fault_summary;            ///< FaultInjector::summary()
  StageTimes times;
  double feature_sim_ms = 0.0;   ///< simulated frontend: the whole track simulation
};

/// "images" or "simulated" for a requested frontend and sequence ("simulated" whenever
/// RunOptions::tracks are given); InputError for an unknown name, or "images" on a sequence
/// without images.
FrontendMode resolve_frontend(FrontendMode requested, const Sequence& seq);

/// Runs the whole pipeline in memory. `plan` may be null (no faults). The IMU stream goes
/// through the injector once, every nominal frame in order through apply_frame (images are
/// loaded lazily, one frame at a time, by `load` or Sequence::load_image). Throws InputError for
/// bad input (config, plan windows, missing image file) and nothing else for faulted data.
RunOutput run_sequence(const Sequence& seq, const RunConfig& cfg, const RunOptions& opt,
                       const faults::FaultPlan* plan, const ImageLoader& load = {},
                       const std::string& plan_source = "fault plan");

/// health.csv: the filter's health per frame, then (images) the frontend's stats columns.
std::string run_health_csv(const RunOutput& run);
/// detections.csv of the run (vio::detections_csv over the frames not rejected).
std::string run_detections_csv(const RunOutput& run);
/// timing.json: per stage and `total` (frontend + backend per stereo frame) count, mean,
/// median, p90, p99, max [ms]; `total_cpu` the same for the thread's CPU time.
Json run_timing_json(const RunOutput& run);
/// timing.csv: one row per nominal frame, `index,t_ns,image_load_ms,faults_ms,frontend_ms,
/// backend_ms,total_ms,total_cpu_ms` (wall time but the last).
std::string run_timing_csv(const RunOutput& run);

/// What `run --eval` scores against and `--init truth` starts from: InputError naming the
/// sequence's ground-truth file (mav0/state_groundtruth_estimate0/data.csv) and `option` when
/// it is missing or holds no pose, or when a row is malformed. A folder that is no EuRoC
/// sequence is left to read_euroc to report.
void require_groundtruth(const std::filesystem::path& in, const std::string& option = "--eval");

/// The whole command: reads SEQ, runs, writes DIR atomically. Returns the exit status.
int run_command(const std::filesystem::path& in, const std::filesystem::path& out,
                const std::filesystem::path& vio_config, const RunOptions& opt, bool force);

}  // namespace vifault::app
