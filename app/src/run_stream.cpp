// `vifault run`: the per-frame loop (images or simulated tracks, faults, filter) and its
// outputs as text (the command itself: run_command.cpp).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/config_keys.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"
#include "vifault/faults/injector.hpp"
#include "vifault/metrics/detection.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/metrics/fault_windows.hpp"

namespace vifault::app {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// R_Bk_Br from the gyro samples over [t0, t1] (piecewise constant rate minus the bias
/// estimate). Empty when the samples do not cover the interval or leave a gap > 50 ms: a
/// sample is held at most 50 ms, also where the gap around it reaches beyond the interval (a
/// rate held through an IMU dropout is no prior: it misleads the tracker in a head turn).
std::optional<Mat3> gyro_rotation(const std::vector<ImuSample>& imu, TimeNs t0, TimeNs t1,
                                  const Vec3& bg) {
  constexpr TimeNs kMaxGap = 50'000'000;
  if (t1 <= t0 || imu.empty() || imu.front().t_ns > t0) return std::nullopt;
  auto it = std::upper_bound(imu.begin(), imu.end(), t0,
                             [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
  --it;  // the last sample at or before t0
  Mat3 R_Br_B = Mat3::Identity();
  TimeNs covered = t0;
  // A stuck gyro repeats its last reading bit for bit (real readings carry noise): over a
  // whole interval of such samples the rate is unknown, as in a gap.
  int samples = 0;
  bool stuck = true;
  const Vec3 first = it->omega_B;
  for (; it != imu.end() && it->t_ns < t1; ++it) {
    ++samples;
    stuck = stuck && it->omega_B == first;
    const TimeNs a = std::max(it->t_ns, t0);
    const TimeNs next_t = std::next(it) == imu.end() ? t1 : std::next(it)->t_ns;
    const TimeNs b = std::min(next_t, t1);
    if (next_t - it->t_ns > kMaxGap || a - covered > kMaxGap) return std::nullopt;
    if (!it->omega_B.allFinite()) return std::nullopt;
    R_Br_B = R_Br_B * so3_exp((it->omega_B - bg) * (static_cast<double>(b - a) * 1e-9));
    covered = b;
  }
  if (t1 - covered > kMaxGap || (stuck && samples > 2)) return std::nullopt;
  return Mat3(R_Br_B.transpose());
}

/// Removes camera `cam`'s observations (a dropped image in the simulated frontend).
void drop_camera(FrameObservations& f, int cam) {
  f.obs.erase(std::remove_if(f.obs.begin(), f.obs.end(),
                             [cam](const FeatureObservation& o) { return o.cam == cam; }),
              f.obs.end());
  (cam == 0 ? f.has_left : f.has_right) = false;
}

/// frontend + backend per frame [ms, wall].
std::vector<double> frame_totals(const StageTimes& t) {
  std::vector<double> total(t.frontend.size());
  for (std::size_t i = 0; i < total.size(); ++i) total[i] = t.frontend[i] + t.backend[i];
  return total;
}

Json timing_stats(std::vector<double> v) {
  Json j = Json::object();
  j["count"] = v.size();
  if (v.empty()) return j;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const auto i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
    return v[i];
  };
  double sum = 0;
  for (double x : v) sum += x;
  j["mean_ms"] = sum / static_cast<double>(v.size());
  j["median_ms"] = q(0.5);
  j["p90_ms"] = q(0.9);
  j["p99_ms"] = q(0.99);
  j["max_ms"] = v.back();
  return j;
}

}  // namespace

FrontendMode resolve_frontend(FrontendMode requested, const Sequence& seq) {
  if (requested == FrontendMode::kAuto)
    return seq.has_images ? FrontendMode::kImages : FrontendMode::kSimulated;
  if (requested == FrontendMode::kImages && !seq.has_images)
    throw InputError(seq.root.string() +
                     ": --frontend images: the sequence has no images (vifault.json says "
                     "has_images false); use --frontend simulated");
  return requested;
}

namespace {

/// The simulated tracks of the sequence's camera times (the simulated frontend), timed into
/// out.feature_sim_ms.
sim::FeatureSimOutput simulated_tracks(const Sequence& seq, const RunConfig& cfg,
                                       std::uint64_t seed, RunOutput& out) {
  const auto t = Clock::now();
  sim::FeatureSimOutput tracks = sim::simulate_features(
      seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib, cfg.feature_sim, seed);
  out.feature_sim_ms = ms_since(t);
  const std::size_t n = seq.cam0.t_ns.size();
  if (tracks.frames.size() != n)
    throw RuntimeFailure("feature simulator returned " + std::to_string(tracks.frames.size()) +
                         " frames for " + std::to_string(n) + " camera times");
  return tracks;
}

}  // namespace

RunOutput run_sequence(const Sequence& seq, const RunConfig& given_cfg, const RunOptions& opt,
                       const faults::FaultPlan* plan, const ImageLoader& load,
                       const std::string& plan_source) {
  // Every problem of the three configs at once, before any work (a config built in code).
  throw_if_invalid(given_cfg.validate(), "run config", "run config");
  const RunConfig cfg = for_sequence(given_cfg, seq);
  RunOutput out;
  const std::vector<FrameObservations>* given = opt.tracks;
  out.frontend = given ? FrontendMode::kSimulated : resolve_frontend(opt.frontend, seq);
  const bool images = out.frontend == FrontendMode::kImages;
  const std::size_t n = given ? given->size() : seq.cam0.t_ns.size();
  if (seq.cam1.t_ns != seq.cam0.t_ns)
    throw InputError(seq.root.string() + ": cam0 and cam1 time stamps differ (stereo expected)");
  if (!images && !given && seq.groundtruth.empty())
    throw InputError(seq.root.string() + ": --frontend simulated needs the sequence's ground truth");

  std::optional<faults::FaultInjector> inj;
  if (plan) {
    out.has_faults = true;
    out.plan = *plan;
    inj.emplace(faults::FaultInjector::for_sequence(*plan, seq, plan_source));
  }
  const std::vector<ImuSample> imu = inj ? inj->apply_imu(seq.imu) : seq.imu;

  const sim::FeatureSimOutput tracks =
      !images && !given ? simulated_tracks(seq, cfg, opt.seed, out) : sim::FeatureSimOutput{};
  std::optional<vio::StereoTracker> tracker;
  if (images) tracker.emplace(cfg.frontend, seq.cam0.calib, seq.cam1.calib);

  vio::Msckf filter(with_init_policy(cfg.msckf, opt.init), seq.cam0.calib, seq.cam1.calib,
                    seq.imu_calib);
  const auto frame_time = [&](std::size_t i) { return given ? (*given)[i].t_ns : seq.cam0.t_ns[i]; };
  if (opt.init == InitMode::kTruth) {
    if (n == 0) throw InputError("--init truth needs a sequence with ground truth and camera frames");
    initialize_from_truth(filter, seq, frame_time(0));
  }

  const cv::Mat placeholder(1, 1, CV_8UC1, cv::Scalar(0));
  out.results.reserve(n);
  for (auto* v : {&out.times.image_load, &out.times.faults, &out.times.frontend,
                  &out.times.backend, &out.times.processing_cpu})
    v->reserve(n);
  std::size_t k = 0;  // next IMU sample to feed
  for (std::size_t i = 0; i < n; ++i) {
    StereoFrame f;
    f.index = given ? (*given)[i].index : static_cast<std::int64_t>(i);
    f.t_ns = frame_time(i);
    auto t = Clock::now();
    if (images) {
      f.left = load ? load(0, i) : seq.load_image(0, i);
      f.right = load ? load(1, i) : seq.load_image(1, i);
    } else {
      f.left = placeholder;
      f.right = placeholder;
    }
    out.times.image_load.push_back(ms_since(t));

    t = Clock::now();
    if (inj) inj->apply_frame(f, images);
    out.times.faults.push_back(ms_since(t));

    t = Clock::now();
    const double cpu0 = thread_cpu_ms();
    FrameObservations obs;
    if (images) {
      std::optional<Mat3> R_prior;
      if (opt.gyro_prior && tracker->reference_t_ns() && filter.initialized()) {
        if (auto R_Bk_Br = gyro_rotation(imu, *tracker->reference_t_ns(), f.t_ns,
                                         filter.state().imu.bg))
          R_prior = vio::camera_rotation_from_body(*R_Bk_Br, seq.cam0.calib.T_B_C);
      }
      obs = tracker->track(f, R_prior);
      out.frontend_stats.push_back(tracker->stats());
    } else {
      obs = given ? (*given)[i] : tracks.frames[i];
      if (f.left.empty()) drop_camera(obs, 0);
      if (f.right.empty()) drop_camera(obs, 1);
    }
    obs.t_ns = f.t_ns;
    obs.index = f.index;
    // The frontend's and the backend's wall windows meet, and the CPU window lies within them.
    const auto t_mid = Clock::now();
    out.times.frontend.push_back(std::chrono::duration<double, std::milli>(t_mid - t).count());

    t = t_mid;
    for (; k < imu.size() && imu[k].t_ns <= obs.t_ns; ++k) filter.add_imu(imu[k]);
    out.results.push_back(
        filter.process_frame(obs, images ? &out.frontend_stats.back() : nullptr));
    const double cpu1 = thread_cpu_ms();
    out.times.backend.push_back(ms_since(t));
    out.times.processing_cpu.push_back(cpu1 - cpu0);
  }
  if (inj) {
    out.fault_events_csv = inj->events_csv();
    out.fault_summary = inj->summary();
  }
  return out;
}

std::string run_detections_csv(const RunOutput& run) {
  std::vector<TimeNs> t;
  std::vector<vio::Verdicts> v;
  t.reserve(run.results.size());
  v.reserve(run.results.size());
  for (const auto& r : run.results) {
    if (r.health.mode == vio::Mode::kRejected) continue;
    t.push_back(r.t_ns);
    v.push_back(r.health.verdicts);
  }
  return vio::detections_csv(t, v);
}

std::string run_health_csv(const RunOutput& run) {
  std::string h = vio::health_csv_header();
  const bool fe = !run.frontend_stats.empty();
  // The frontend columns follow the filter's, without their own t_ns and index.
  auto tail = [](const std::string& s) {
    const auto c1 = s.find(',');
    const auto c2 = c1 == std::string::npos ? c1 : s.find(',', c1 + 1);
    return c2 == std::string::npos ? std::string() : s.substr(c2);
  };
  auto chomp = [](std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    return s;
  };
  std::string out = fe ? chomp(h) + tail(vio::frontend_stats_csv_header()) + "\n" : h;
  for (std::size_t i = 0; i < run.results.size(); ++i) {
    const std::string row = vio::health_csv_row(run.results[i].health);
    out += fe ? chomp(row) + tail(vio::frontend_stats_csv_row(run.frontend_stats[i])) + "\n" : row;
  }
  return out;
}

Json run_timing_json(const RunOutput& run) {
  Json j;
  j["frontend"] = to_string(run.frontend);
  j["frames"] = run.results.size();
  if (run.frontend == FrontendMode::kSimulated) j["feature_sim_ms"] = run.feature_sim_ms;
  j["image_load"] = timing_stats(run.times.image_load);
  j["faults"] = timing_stats(run.times.faults);
  j["frontend_track"] = timing_stats(run.times.frontend);
  j["backend"] = timing_stats(run.times.backend);
  j["total"] = timing_stats(frame_totals(run.times));
  j["total_cpu"] = timing_stats(run.times.processing_cpu);
  j["note"] =
      "total = frontend_track + backend per stereo frame, wall time; total_cpu = the thread's CPU "
      "time over the same; not deterministic";
  return j;
}

std::string run_timing_csv(const RunOutput& run) {
  const StageTimes& t = run.times;
  const std::vector<double> total = frame_totals(t);
  std::string s =
      "index,t_ns,image_load_ms,faults_ms,frontend_ms,backend_ms,total_ms,total_cpu_ms\n";
  char line[256];
  for (std::size_t i = 0; i < run.results.size(); ++i) {
    std::snprintf(line, sizeof line, "%lld,%lld,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n",
                  static_cast<long long>(run.results[i].health.index),
                  static_cast<long long>(run.results[i].t_ns), t.image_load[i], t.faults[i],
                  t.frontend[i], t.backend[i], total[i], t.processing_cpu[i]);
    s += line;
  }
  return s;
}

}  // namespace vifault::app
