// `vifault run`: the command, reading the sequence, running it (run_stream.cpp) and writing
// its outputs and, with --eval, its metrics.
#include <array>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>

#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/metrics/detection.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/metrics/fault_windows.hpp"

namespace vifault::app {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Reads the images from `store`: one buffer per camera, refilled frame after frame (a fresh
/// image per frame cost its page faults), unless something still holds a view of the last
/// image: then a new one.
ImageLoader frame_store_loader(FrameStore& store) {
  return [&store, buf = std::array<cv::Mat, 2>{}](int cam, std::size_t i) mutable {
    cv::Mat& b = buf[static_cast<std::size_t>(cam)];
    if (b.u != nullptr && b.u->refcount > 1) b.release();
    store.copy_image(cam, i, b);
    return b;
  };
}

/// The run's files but the metrics: estimate, health, detections, the effective config, the
/// faults' records and the timing.
void write_run_files(const std::filesystem::path& dir, const std::filesystem::path& in,
                     const RunOptions& opt, const RunConfig& cfg, const Sequence& seq,
                     const RunOutput& run, const std::vector<StampedPose>& poses, double t_read,
                     double t_run) {
  write_tum(dir / "estimate.tum", poses);
  write_text_file(dir / "estimate.csv", estimate_csv(run.results));
  write_text_file(dir / "health.csv", run_health_csv(run));
  write_text_file(dir / "detections.csv", run_detections_csv(run));
  Json eff;
  eff["input"] = in.string();
  eff["frontend"] = to_string(run.frontend);
  eff["frontend_requested"] = to_string(opt.frontend);
  eff["init"] = to_string(opt.init);
  eff["resilience"] = cfg.msckf.resilience.mitigation ? "on" : "off";
  eff["seed"] = opt.seed;
  eff["gyro_prior"] = opt.gyro_prior;
  eff["faults"] = opt.faults.empty() ? Json() : Json(opt.faults.string());
  eff["vio"] = to_json(for_sequence(cfg, seq));
  write_text_file(dir / "config.json", eff.dump(2) + "\n");
  if (run.has_faults) {
    write_text_file(dir / "fault_events.csv", run.fault_events_csv);
    write_text_file(dir / "fault_summary.json", run.fault_summary.dump(2) + "\n");
    write_text_file(dir / "fault_plan.json", faults::to_json(run.plan).dump(2) + "\n");
  }
  Json tj = run_timing_json(run);
  tj["read_sequence_ms"] = t_read;
  tj["run_ms"] = t_run;
  write_text_file(dir / "timing.json", tj.dump(2) + "\n");
  write_text_file(dir / "timing.csv", run_timing_csv(run));
}

/// --eval: metrics.json and errors.csv, scored as written to estimate.tum, so that `vifault
/// eval` of that file, and the same trajectory from an external estimator, give these numbers
/// to the last digit. Without an estimate (fewer than two poses) metrics.json records it as an
/// external estimator's run would be.
void write_run_metrics(const std::filesystem::path& dir, const Sequence& seq,
                       const RunOutput& run, const RunOptions& opt, bool no_estimate) {
  const std::vector<StampedPose> est = read_tum(dir / "estimate.tum");
  if (no_estimate) {
    Json mj;
    mj["error"] = "the filter gave " + std::to_string(est.size()) +
                  " poses: it did not initialize (see health.csv)";
    mj["estimator"] = {{"name", "internal"}, {"status", "no_output"}, {"coverage", 0.0},
                       {"time_to_first_pose_s", nullptr}};
    write_text_file(dir / "metrics.json", mj.dump(2) + "\n");
    return;
  }
  std::vector<StampedPose> ref;
  ref.reserve(seq.groundtruth.size());
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  metrics::EvalOptions eo;
  const bool faulted = run.has_faults && !run.fault_events_csv.empty();
  if (faulted)
    eo.fault_windows = metrics::parse_fault_windows(run.fault_events_csv, "fault_events.csv");
  const metrics::Evaluation ev = metrics::evaluate(est, ref, eo);
  Json mj = metrics::to_json(ev);
  mj["initialization"] = initialization_summary(run.results, opt.init);
  const Nees ne = compute_nees(run.results, seq.groundtruth);
  mj["nees"] = {{"position_mean", ne.position}, {"orientation_mean", ne.orientation},
                {"frames", ne.n}};
  if (faulted) {
    // The fault monitors' detections scored against the fault log (docs/metrics.md).
    const metrics::DetectionLog log =
        metrics::parse_detections(run_detections_csv(run), "detections.csv");
    const auto windows =
        metrics::parse_stream_fault_windows(run.fault_events_csv, "fault_events.csv");
    mj["detection"] = metrics::to_json(metrics::score_detections(log, windows, eo.detection));
  }
  write_text_file(dir / "errors.csv", metrics::error_series_csv(ev));
  write_text_file(dir / "metrics.json", mj.dump(2) + "\n");
}

}  // namespace

int run_command(const std::filesystem::path& in, const std::filesystem::path& out,
                const std::filesystem::path& vio_config, const RunOptions& opt, bool force) {
  RunConfig cfg = vio_config.empty() ? RunConfig() : load_run_config(vio_config);
  if (!opt.resilience.empty()) cfg.msckf.resilience.mitigation = opt.resilience == "on";
  cfg.msckf = with_init_policy(cfg.msckf, opt.init);
  std::optional<faults::FaultPlan> plan;
  if (!opt.faults.empty()) plan = faults::load_fault_plan(opt.faults);
  AtomicOutputDir dir(out, force);
  auto t = Clock::now();
  const Sequence seq = read_euroc(in);
  if (opt.eval && seq.groundtruth.empty()) require_groundtruth(in, "--eval");  // names the file
  std::unique_ptr<FrameStore> store;
  ImageLoader load;
  if (!opt.frame_store.empty()) {
    store = std::make_unique<FrameStore>(seq, opt.frame_store);
    load = frame_store_loader(*store);
  }
  const double t_read = ms_since(t);
  t = Clock::now();
  const RunOutput run =
      run_sequence(seq, cfg, opt, plan ? &*plan : nullptr, load, opt.faults.string());
  const double t_run = ms_since(t);
  const std::vector<StampedPose> poses = estimate_poses(run.results);
  write_run_files(dir.path(), in, opt, cfg, seq, run, poses, t_read, t_run);
  // Fewer than two poses: the filter never initialized (e.g. no rest to start from). The run is
  // complete, with no estimate: exit 3 and one line, with or without --eval, as an external
  // estimator's run with status no_output.
  const bool no_estimate = poses.size() < 2;
  if (opt.eval) write_run_metrics(dir.path(), seq, run, opt, no_estimate);
  dir.commit();
  if (!no_estimate) return 0;
  std::fprintf(stderr,
               "vifault: run: no estimate: the filter gave %zu poses, it did not initialize "
               "(see %s)\n",
               poses.size(), (out / "health.csv").c_str());
  return kExitEstimatorFailed;
}

}  // namespace vifault::app
