// In-memory sequence simulation and the EuRoC ASL writer.
#include "vifault/sim/simulate.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <mutex>
#include <numbers>
#include <thread>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/png_io.hpp"
#include "vifault/core/rng.hpp"

namespace vifault::sim {
namespace fs = std::filesystem;

std::size_t imu_sample_count(const SimulateConfig& cfg) {
  const TimeNs dt = imu_period_ns(cfg.imu.rate_hz);
  return static_cast<std::size_t>(s_to_ns(cfg.duration_s) / dt) + 1;
}

std::size_t camera_decimation(const SimulateConfig& cfg) {
  return static_cast<std::size_t>(std::llround(cfg.imu.rate_hz / cfg.camera_rate_hz));
}

bool camera_on_imu_times(const SimulateConfig& cfg) {
  const double ratio = cfg.imu.rate_hz / cfg.camera_rate_hz;
  const long long r = std::llround(ratio);
  return r >= 1 && std::abs(ratio - static_cast<double>(r)) <= 1e-9 &&
         imu_period_ns(cfg.imu.rate_hz) * r == std::llround(1e9 / cfg.camera_rate_hz);
}

std::vector<TimeNs> camera_times(const SimulateConfig& cfg, TimeNs t_first, TimeNs t_last) {
  std::vector<TimeNs> t;
  if (camera_on_imu_times(cfg)) {
    const TimeNs step = imu_period_ns(cfg.imu.rate_hz) * static_cast<TimeNs>(camera_decimation(cfg));
    for (TimeNs x = t_first; x <= t_last; x += step) t.push_back(x);
    return t;
  }
  const double period_ns = 1e9 / cfg.camera_rate_hz;
  for (long long k = 0;; ++k) {
    const TimeNs x = t_first + std::llround(static_cast<double>(k) * period_ns);
    if (x > t_last) break;
    t.push_back(x);
  }
  return t;
}

namespace {

std::unique_ptr<Trajectory> make_unshifted(const SimulateConfig& cfg) {
  const TrajectoryConfig& tc = cfg.trajectory;
  // Plan slightly past the last IMU sample so the end is always covered.
  const double dur = cfg.duration_s + tc.start_s + 1.0;
  if (tc.type == "xr_walk") {
    XrWalkParams p = tc.xr_walk;
    p.duration_s = dur;
    p.seed = tc.seed;
    return make_xr_walk(p);
  }
  if (tc.type == "circle") {
    CircleParams p = tc.circle;
    p.duration_s = dur;
    return make_circle(p);
  }
  if (tc.type == "static") {
    const Mat3 R =
        Eigen::AngleAxisd(tc.static_yaw_deg * std::numbers::pi / 180.0, Vec3::UnitZ()) *
        R_level();
    return make_static(Pose(R, tc.static_position_m), dur);
  }
  if (tc.type == "file") return make_file_trajectory(tc.file, tc.fit);
  throw InputError("key 'trajectory.type': '" + tc.type +
                   "' is not one of: circle, file, static, xr_walk");
}

}  // namespace

std::unique_ptr<Trajectory> make_trajectory(const SimulateConfig& cfg) {
  const TrajectoryConfig& tc = cfg.trajectory;
  auto t = make_unshifted(cfg);
  if (tc.start_s > 0.0) t = make_time_shifted(std::move(t), tc.start_s);
  // A rig's cameras look where the head looks: its body turned so that the head frame of its
  // cameras (R_level_of) takes the place of EuRoC's (R_level).
  if (cfg.rig_calib)
    t = make_body_rotated(std::move(t),
                          R_level().transpose() * R_level_of(cfg.rig_calib->cam0, cfg.rig_calib->cam1));
  if (tc.type == "file") {
    const TimeNs need =
        static_cast<TimeNs>(imu_sample_count(cfg) - 1) * imu_period_ns(cfg.imu.rate_hz);
    const TimeNs have = t->t_end_ns() - t->t_begin_ns();
    if (need > have)
      throw InputError(tc.file + ": trajectory lasts " + std::to_string(ns_to_s(have)) +
                       " s after key 'trajectory.start_s', shorter than key 'duration_s' = " +
                       std::to_string(cfg.duration_s) + " s");
  }
  return t;
}

namespace {

// Camera times between IMU samples get ground-truth rows of their own (the exact pose and
// velocity of the trajectory there, the biases of the IMU sample before), so that the
// renderer, the feature simulator and the metrics find the truth at every camera time.
void add_camera_time_truth(Sequence& seq, const Trajectory& traj) {
  const TimeNs traj_t0 = traj.t_begin_ns(), seq_t0 = seq.imu.front().t_ns;
  std::vector<GroundTruthState> extra;
  std::size_t j = 0;
  const auto& gt = seq.groundtruth;
  for (const TimeNs t : seq.cam0.t_ns) {
    while (j + 1 < gt.size() && gt[j + 1].t_ns <= t) ++j;
    if (gt[j].t_ns == t) continue;
    const Kinematics kin = traj.at(traj_t0 + (t - seq_t0));
    GroundTruthState g = gt[j];
    g.t_ns = t;
    g.T_W_B = kin.T_W_B;
    g.v_W_B = kin.v_W;
    extra.push_back(g);
  }
  std::vector<GroundTruthState> all;
  all.reserve(gt.size() + extra.size());
  std::merge(gt.begin(), gt.end(), extra.begin(), extra.end(), std::back_inserter(all),
             [](const GroundTruthState& a, const GroundTruthState& b) { return a.t_ns < b.t_ns; });
  seq.groundtruth = std::move(all);
}

}  // namespace

Sequence simulate_sequence(const SimulateConfig& cfg) {
  require_valid(cfg);
  const auto traj = make_trajectory(cfg);
  return simulate_sequence(cfg, *traj);
}

Sequence simulate_sequence(const SimulateConfig& cfg, const Trajectory& traj) {
  Sequence seq;
  seq.has_images = false;
  seq.cam0.calib = cfg.rig_calib ? cfg.rig_calib->cam0 : euroc_cam0();
  seq.cam1.calib = cfg.rig_calib ? cfg.rig_calib->cam1 : euroc_cam1();
  seq.cam0.calib.rate_hz = seq.cam1.calib.rate_hz = cfg.camera_rate_hz;
  seq.imu_calib.rate_hz = cfg.imu.rate_hz;
  seq.imu_calib.noise = cfg.imu.noise;
  const std::size_t n = imu_sample_count(cfg);
  ImuSynthesis s = synthesize_imu(traj, cfg.imu, cfg.seed, cfg.start_time_ns, n, true);
  seq.imu = std::move(s.imu);
  seq.groundtruth = std::move(s.groundtruth);
  // What is written must read back (read_euroc refuses NaN and Inf): parse_simulate_config
  // bounds every value so that this holds; this check names a sample that still overflowed.
  for (std::size_t i = 0; i < seq.imu.size(); ++i) {
    const ImuSample& m = seq.imu[i];
    if (!m.omega_B.allFinite() || !m.a_B.allFinite())
      throw InputError("simulate: IMU sample " + std::to_string(i) + " (t " +
                       std::to_string(m.t_ns) +
                       " ns) is not finite: the config's 'imu' values (scale, bias_init, "
                       "vibration) or its trajectory are too extreme");
  }
  for (std::size_t i = 0; i < seq.groundtruth.size(); ++i) {
    const GroundTruthState& g = seq.groundtruth[i];
    if (!g.T_W_B.p.allFinite() || !g.T_W_B.q.coeffs().allFinite() || !g.v_W_B.allFinite() ||
        !g.bg.allFinite() || !g.ba.allFinite())
      throw InputError("simulate: ground-truth pose " + std::to_string(i) + " (t " +
                       std::to_string(g.t_ns) +
                       " ns) is not finite: the config's trajectory or 'imu' values are too "
                       "extreme");
  }
  for (const TimeNs t : camera_times(cfg, seq.imu.front().t_ns, seq.imu.back().t_ns)) {
    const std::string f = std::to_string(camera_stamp_ns(seq.cam0.calib, t)) + ".png";
    for (CameraStream* c : {&seq.cam0, &seq.cam1}) {
      c->t_ns.push_back(t);
      c->filenames.push_back(f);
    }
  }
  if (!camera_on_imu_times(cfg)) add_camera_time_truth(seq, traj);
  return seq;
}

std::string content_hash(const fs::path& dir) {
  std::vector<std::string> rel;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = e.path().extension().string();
    if (ext == ".csv" || ext == ".yaml") rel.push_back(fs::relative(e.path(), dir).generic_string());
  }
  std::sort(rel.begin(), rel.end());
  std::string all;
  for (const auto& r : rel) {
    all += r;
    all += '\n';
    all += read_text_file(dir / r);
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, fnv1a64(all));
  return buf;
}

namespace {

/// Pose of the body at camera time t (the ground truth holds every IMU time).
const Pose& camera_pose(const Sequence& seq, TimeNs t, std::size_t& cursor) {
  while (cursor + 1 < seq.groundtruth.size() && seq.groundtruth[cursor].t_ns < t) ++cursor;
  if (seq.groundtruth.empty() || seq.groundtruth[cursor].t_ns != t)
    throw RuntimeFailure("write_sequence: no ground-truth pose at camera time " +
                         std::to_string(t));
  return seq.groundtruth[cursor].T_W_B;
}

void check_image(const cv::Mat& m, const CameraCalib& c, std::size_t i, const char* which) {
  if (m.type() != CV_8UC1 || m.cols != c.model.width() || m.rows != c.model.height())
    throw RuntimeFailure(std::string("image source: ") + which + " image of frame " +
                         std::to_string(i) + " is not " + std::to_string(c.model.width()) + "x" +
                         std::to_string(c.model.height()) + " 8-bit grey");
}

void check_depth(const cv::Mat& m, const CameraCalib& c, std::size_t i, const char* which) {
  if (m.type() != CV_16UC1 || m.cols != c.model.width() || m.rows != c.model.height())
    throw RuntimeFailure(std::string("image source: ") + which + " depth map of frame " +
                         std::to_string(i) + " is not " + std::to_string(c.model.width()) + "x" +
                         std::to_string(c.model.height()) + " 16-bit");
}

/// PNG encoding and file writes on one worker thread, so that the next frame renders while the
/// last one is written. A bounded queue (two frames) keeps memory flat; the first write error
/// stops the worker and is rethrown on the caller's thread.
class FrameWriter {
 public:
  using WriteFn = std::function<void(std::size_t, const StereoFrame&)>;
  explicit FrameWriter(WriteFn write) : write_(std::move(write)), worker_([this] { loop(); }) {}
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;
  ~FrameWriter() { stop(); }

  void push(std::size_t i, StereoFrame f) {
    std::unique_lock lock(m_);
    room_.wait(lock, [this] { return queue_.size() < kCapacity || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.emplace_back(i, std::move(f));
    ready_.notify_one();
  }
  /// Writes what is queued, stops the worker, rethrows its error if any.
  void finish() {
    stop();
    if (error_) std::rethrow_exception(error_);
  }

 private:
  static constexpr std::size_t kCapacity = 2;
  void stop() {
    {
      std::lock_guard lock(m_);
      closed_ = true;
    }
    ready_.notify_all();
    if (worker_.joinable()) worker_.join();
  }
  void loop() {
    for (;;) {
      std::pair<std::size_t, StereoFrame> job;
      {
        std::unique_lock lock(m_);
        ready_.wait(lock, [this] { return !queue_.empty() || closed_; });
        if (queue_.empty()) return;
        job = std::move(queue_.front());
        queue_.pop_front();
      }
      room_.notify_one();
      try {
        write_(job.first, job.second);
      } catch (...) {
        std::lock_guard lock(m_);
        error_ = std::current_exception();
        queue_.clear();
        room_.notify_all();
        return;
      }
    }
  }

  WriteFn write_;
  std::mutex m_;
  std::condition_variable ready_, room_;
  std::deque<std::pair<std::size_t, StereoFrame>> queue_;
  bool closed_ = false;
  std::exception_ptr error_;
  std::thread worker_;  // last: starts after the members above exist
};

}  // namespace

void write_sequence(const fs::path& dir, const Sequence& seq, const SimulateConfig& cfg,
                    const WriteOptions& opt) {
  Sequence out = seq;
  out.has_images = static_cast<bool>(opt.images);
  write_euroc_metadata(dir, out);
  const std::size_t nf = seq.cam0.t_ns.size();
  bool with_depth = false;
  if (opt.images) {
    // Camera images as stored (uncompressed) PNGs: sensor noise leaves deflate little to gain
    // (64 % of the size at best) at 5x the decode time; depth maps, smooth, are compressed.
    const fs::path d0 = dir / "mav0" / "depth0" / "data";
    const fs::path d1 = dir / "mav0" / "depth1" / "data";
    FrameWriter writer([&](std::size_t i, const StereoFrame& f) {
      write_png_gray(dir / "mav0" / "cam0" / "data" / seq.cam0.filenames[i], f.left);
      write_png_gray(dir / "mav0" / "cam1" / "data" / seq.cam1.filenames[i], f.right);
      if (!f.depth0.empty()) {
        write_png_gray(d0 / seq.cam0.filenames[i], f.depth0, PngCompression::small);
        write_png_gray(d1 / seq.cam1.filenames[i], f.depth1, PngCompression::small);
      }
      if (opt.progress) opt.progress(i + 1, nf);
    });
    std::size_t cursor = 0;
    for (std::size_t i = 0; i < nf; ++i) {
      const TimeNs t = seq.cam0.t_ns[i];
      StereoFrame f;
      opt.images(i, t, camera_pose(seq, t, cursor), f);
      check_image(f.left, seq.cam0.calib, i, "left");
      check_image(f.right, seq.cam1.calib, i, "right");
      const bool depth = !f.depth0.empty() || !f.depth1.empty();
      if (i == 0 && depth) {
        with_depth = true;
        fs::create_directories(d0);
        fs::create_directories(d1);
      }
      if (depth != with_depth)
        throw RuntimeFailure("image source: frame " + std::to_string(i) +
                             (depth ? " has depth maps, frame 0 had none" : " lacks the depth maps frame 0 had"));
      if (depth) {
        check_depth(f.depth0, seq.cam0.calib, i, "left");
        check_depth(f.depth1, seq.cam1.calib, i, "right");
      }
      writer.push(i, std::move(f));
    }
    writer.finish();
    if (with_depth) {
      write_camera_csv(dir / "mav0" / "depth0" / "data.csv", seq.cam0);
      write_camera_csv(dir / "mav0" / "depth1" / "data.csv", seq.cam1);
    }
  } else if (opt.progress) {
    opt.progress(nf, nf);
  }
  Json meta;
  meta["generator"] = "vifault simulate";
  meta["generator_version"] = kSimGeneratorVersion;
  if (!opt.app_version.empty()) meta["app_version"] = opt.app_version;
  meta["seed"] = cfg.seed;
  meta["trajectory_seed"] = cfg.trajectory.seed;
  meta["trajectory"] = cfg.trajectory.type;
  meta["has_images"] = out.has_images;
  meta["has_depth"] = with_depth;
  meta["imu_samples"] = seq.imu.size();
  meta["camera_frames"] = nf;
  meta["config"] = to_json(cfg);
  if (cfg.trajectory.type == "file") {
    // The fit is deterministic: refitting gives the trajectory the sequence was sampled from.
    const auto traj = make_trajectory(cfg);
    const auto* spline = dynamic_cast<const SplineTrajectory*>(traj.get());
    if (spline != nullptr) {
      const SplineFitReport& r = spline->fit_report();
      meta["trajectory_fit"] = {{"method", r.method},
                                {"samples", r.samples},
                                {"sample_rate_hz", r.sample_rate_hz},
                                {"position_noise_mm", r.position_noise_m * 1e3},
                                {"rotation_noise_deg", r.rotation_noise_deg},
                                {"knot_spacing_position_s", r.knot_spacing_position_s},
                                {"knot_spacing_rotation_s", r.knot_spacing_rotation_s},
                                {"cutoff_position_hz", r.cutoff_position_hz},
                                {"cutoff_rotation_hz", r.cutoff_rotation_hz},
                                {"rms_position_mm", r.rms_position_m * 1e3},
                                {"max_position_mm", r.max_position_m * 1e3},
                                {"rms_rotation_deg", r.rms_rotation_deg},
                                {"max_rotation_deg", r.max_rotation_deg},
                                {"rotation_iterations", r.rotation_iterations}};
    }
  }
  meta["content_hash"] = {{"algorithm", "fnv1a64"},
                          {"covers", "mav0/**/*.csv and *.yaml, sorted by path"},
                          {"value", content_hash(dir)}};
  write_text_file(dir / "vifault.json", meta.dump(2) + "\n");
}

}  // namespace vifault::sim
