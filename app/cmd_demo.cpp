// vifault demo --campaign DIR [--run ID] --out demo.mp4: a short teaching video. Left: the left
// camera as the VIO saw it (faults applied) with the tracked features and the active fault
// written on it; right: the trajectory growing, faulted run in colour against the baseline
// (black) and the truth (grey), top view, all SE(3)-aligned to the truth.
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "vifault/app/command.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/injector.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/metrics/alignment.hpp"
#include "vifault/metrics/association.hpp"
#include "vifault/vio/frontend.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

// Estimate poses aligned (SE(3), Umeyama on the matched positions) to the ground truth.
std::vector<StampedPose> aligned_to(const std::vector<StampedPose>& est,
                                    const std::vector<StampedPose>& ref) {
  const metrics::Association as = metrics::associate(est, ref, metrics::AssociationOptions{});
  std::vector<Vec3> pe, pr;
  for (const auto& m : as.pairs) {
    if (!m.finite) continue;
    pe.push_back(est[m.est_index].T.p);
    pr.push_back(ref[m.ref_index].T.p);
  }
  if (pe.size() < 3) return est;
  const metrics::Alignment al = metrics::umeyama(pe, pr, false);
  std::vector<StampedPose> out;
  for (const auto& s : est) out.push_back({s.t_ns, al.apply(s.T)});
  return out;
}

// ffmpeg reading raw frames from a pipe into `tmp`, its messages into `log`. If ffmpeg stops
// early (it cannot write `tmp`, or it is missing), a write into the pipe would raise SIGPIPE and
// kill vifault before any clean-up: while the object lives SIGPIPE is ignored in this process
// (not in ffmpeg, started before), so the write fails instead. When destroyed it closes the
// pipe and removes the log and `tmp` (unless renamed into place by then).
class FfmpegPipe {
 public:
  FfmpegPipe(const std::string& command, fs::path tmp, fs::path log)
      : tmp_(std::move(tmp)), log_(std::move(log)) {
    pipe_ = ::popen((command + " 2>" + shell_quote(log_.string())).c_str(), "w");
    if (pipe_ == nullptr) throw RuntimeFailure("cannot start ffmpeg (is it installed?)");
    struct sigaction sa {};
    sa.sa_handler = SIG_IGN;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGPIPE, &sa, &old_);
  }
  ~FfmpegPipe() {
    if (pipe_ != nullptr) ::pclose(pipe_);
    ::sigaction(SIGPIPE, &old_, nullptr);
    std::error_code ec;
    fs::remove(tmp_, ec);  // gone already once renamed into place
    fs::remove(log_, ec);
  }
  FfmpegPipe(const FfmpegPipe&) = delete;
  FfmpegPipe& operator=(const FfmpegPipe&) = delete;

  /// False once ffmpeg no longer reads.
  bool write(const void* data, std::size_t n) { return std::fwrite(data, 1, n, pipe_) == n; }
  /// Waits for ffmpeg; RuntimeFailure with its last message line if it failed.
  void finish(const fs::path& out) {
    const int rc = ::pclose(pipe_);
    pipe_ = nullptr;
    if (rc != 0) {
      std::string msg;
      std::error_code ec;
      if (fs::exists(log_, ec)) msg = read_text_file(log_);
      while (!msg.empty() && (msg.back() == '\n' || msg.back() == '\r' || msg.back() == ' '))
        msg.pop_back();
      msg =
          msg.substr(msg.find_last_of('\n') == std::string::npos ? 0 : msg.find_last_of('\n') + 1);
      throw RuntimeFailure("ffmpeg failed writing " + out.string() +
                           (msg.empty() ? "" : ": " + msg));
    }
  }

 private:
  FILE* pipe_ = nullptr;
  fs::path tmp_, log_;
  struct sigaction old_ {};
};

// The folder name of the run's baseline: with results.json, the row of family "baseline" with
// the run's estimator and resilience pass (a campaign with `estimators` has one per estimator);
// a run id that is not in results.json is refused. Without results.json, "baseline".
std::string baseline_dir_name(const fs::path& camp, const std::string& run) {
  const fs::path res_file = camp / "results.json";
  if (!fs::exists(res_file)) return "baseline";
  const Json res = load_json_file(res_file);
  if (!res.is_object() || !res.contains("runs") || !res["runs"].is_array())
    throw InputError(res_file.string() + ": key 'runs': expected an array of runs");
  auto str = [](const Json& row, const char* k) {
    return row.is_object() && row.contains(k) && row[k].is_string() ? row[k].get<std::string>()
                                                                    : std::string();
  };
  const Json* mine = nullptr;
  for (const auto& row : res["runs"])
    if (str(row, "id") == run) mine = &row;
  if (mine == nullptr)
    throw InputError(res_file.string() + ": no run '" + run + "' (see results.csv for run ids)");
  for (const auto& row : res["runs"])
    if (str(row, "family") == "baseline" && str(row, "estimator") == str(*mine, "estimator") &&
        str(row, "resilience") == str(*mine, "resilience"))
      return safe_file_name(str(row, "id"));
  throw InputError(res_file.string() + ": no baseline run for '" + run + "'");
}

struct DemoArgs {
  std::string campaign, run = "duration_camera_drop/50 frames", out;
  double start_s = 0, duration_s = 20;
  bool force = false;
};

/// The campaign's sequence (its sequence.txt), which must have images.
Sequence campaign_sequence(const fs::path& camp) {
  if (!fs::exists(camp / "sequence.txt"))
    throw InputError(camp.string() + ": not a campaign output folder (no sequence.txt)");
  std::string seq_dir = read_text_file(camp / "sequence.txt");
  while (!seq_dir.empty() && (seq_dir.back() == '\n' || seq_dir.back() == ' ')) seq_dir.pop_back();
  Sequence seq = read_euroc(seq_dir);
  if (!seq.has_images) throw InputError(seq_dir + ": the sequence has no images to show");
  return seq;
}

/// The clip [t_begin, t_end]: from --start (default 5 s before the first fault window) for
/// --duration, within the sequence.
std::pair<TimeNs, TimeNs> clip_window(const DemoArgs& a, bool start_given, const Sequence& seq,
                                      const faults::FaultInjector& inj) {
  const TimeNs t0 = seq.cam0.t_ns.front();
  double start = a.start_s;
  if (!start_given) {
    start = 0;
    if (!inj.windows().empty())
      start = std::max(0.0, ns_to_s(inj.windows().front().t_start_ns - t0) - 5.0);
  }
  const double length_s = ns_to_s(seq.cam0.t_ns.back() - t0);
  if (start > length_s)
    throw InputError("--start: " + std::to_string(start) +
                     " s is past the end of the sequence (" + std::to_string(length_s) + " s)");
  const TimeNs t_begin = t0 + s_to_ns(start);
  return {t_begin, t_begin + s_to_ns(std::min(a.duration_s, length_s - start + 1.0))};
}

constexpr int kCamW = 752, kCamH = 480, kPlotW = 480;  // panel sizes [px]

/// The trajectory panel: a top view scaled to the truth's bounding box with a margin, drawn
/// incrementally as the clip advances.
class TopView {
 public:
  explicit TopView(const std::vector<StampedPose>& gt)
      : img_(kCamH, kPlotW, CV_8UC3, cv::Scalar(255, 255, 255)) {
    for (const auto& g : gt) {
      lo_ = lo_.cwiseMin(g.T.p.head<2>());
      hi_ = hi_.cwiseMax(g.T.p.head<2>());
    }
    lo_ -= Vec2(1, 1);
    hi_ += Vec2(1, 1);
    scale_ = std::min((kPlotW - 20) / (hi_.x() - lo_.x()), (kCamH - 60) / (hi_.y() - lo_.y()));
  }
  /// Draws the segments of `tr` from index k up to time t.
  void advance(const std::vector<StampedPose>& tr, std::size_t& k, TimeNs t, const cv::Scalar& c,
               int w) {
    while (k + 1 < tr.size() && tr[k + 1].t_ns <= t) {
      if (metrics::is_finite(tr[k].T) && metrics::is_finite(tr[k + 1].T))
        cv::line(img_, px(tr[k].T.p), px(tr[k + 1].T.p), c, w, cv::LINE_AA);
      ++k;
    }
  }
  const cv::Mat& image() const { return img_; }

 private:
  cv::Point px(const Vec3& p) const {
    return cv::Point(static_cast<int>(10 + (p.x() - lo_.x()) * scale_),
                     static_cast<int>(kCamH - 30 - (p.y() - lo_.y()) * scale_));
  }
  cv::Mat img_;
  Vec2 lo_{1e9, 1e9}, hi_{-1e9, -1e9};
  double scale_ = 1.0;
};

/// The ids of the plan's faults active at t, joined by " + " (empty: none).
std::string active_faults(const faults::FaultInjector& inj, const faults::FaultPlan& plan,
                          TimeNs t) {
  std::string text;
  for (std::size_t w = 0; w < inj.windows().size(); ++w) {
    const auto& win = inj.windows()[w];
    if (t >= win.t_start_ns && t <= win.t_end_ns)
      text += (text.empty() ? "" : " + ") + plan.faults[w].id;
  }
  return text;
}

/// The camera panel: the left image as the VIO saw it, its features, the time and the fault.
cv::Mat camera_panel(const StereoFrame& f, const FrameObservations& obs, double t_s,
                     const std::string& fault_text) {
  cv::Mat left;
  if (f.left.empty()) {
    left = cv::Mat(kCamH, kCamW, CV_8UC3, cv::Scalar(40, 0, 0));
    cv::putText(left, "NO FRAME", cv::Point(270, 250), cv::FONT_HERSHEY_SIMPLEX, 1.2,
                cv::Scalar(255, 255, 255), 2);
  } else {
    cv::cvtColor(f.left, left, cv::COLOR_GRAY2BGR);
  }
  for (const auto& o : obs.obs)
    if (o.cam == 0)
      cv::circle(left, cv::Point(static_cast<int>(o.uv.x()), static_cast<int>(o.uv.y())), 3,
                 cv::Scalar(0, 220, 0), 1, cv::LINE_AA);
  char buf[160];
  std::snprintf(buf, sizeof buf, "t = %.2f s   features %zu", t_s, obs.obs.size());
  cv::putText(left, buf, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 255, 255),
              2);
  if (!fault_text.empty())
    cv::putText(left, "FAULT: " + fault_text, cv::Point(10, 52), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                cv::Scalar(0, 0, 255), 2);
  return left;
}

/// The video of one campaign run (the command's action).
int demo_video(const DemoArgs& a, bool start_given) {
  const fs::path camp = a.campaign;
  const fs::path out = a.out;
  std::error_code ec;
  if (fs::is_directory(out, ec))
    throw InputError(out.string() + ": is a folder, expected an MP4 file");
  if (fs::exists(out, ec) && !a.force)
    throw InputError(out.string() + ": already exists (use --force)");
  const Sequence seq = campaign_sequence(camp);
  const std::string base_name = baseline_dir_name(camp, a.run);
  const std::string name = safe_file_name(a.run);
  const fs::path run_dir = camp / "runs" / name;
  if (!fs::exists(run_dir / "estimate.tum"))
    throw InputError(run_dir.string() + ": no such complete run (see results.csv for run ids)");
  const fs::path plan_file = camp / "plans" / (name + ".json");
  const faults::FaultPlan plan =
      fs::exists(plan_file)
          ? faults::load_fault_plan(plan_file)
          : faults::parse_fault_plan(Json::parse(R"({"faults": []})"), "empty plan");
  faults::FaultInjector inj = faults::FaultInjector::for_sequence(plan, seq, plan_file.string());

  std::vector<StampedPose> gt;
  for (const auto& g : seq.groundtruth) gt.push_back({g.t_ns, g.T_W_B});
  const auto est = aligned_to(read_tum(run_dir / "estimate.tum"), gt);
  const auto base = aligned_to(read_tum(camp / "runs" / base_name / "estimate.tum"), gt);
  const TimeNs t0 = seq.cam0.t_ns.front();
  const auto [t_begin, t_end] = clip_window(a, start_given, seq, inj);
  TopView top(gt);

  // The output's folder is made as every output folder is (AtomicOutputDir).
  const fs::path parent = fs::absolute(out).parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string() + ": cannot create output folder: " + ec.message());
  const fs::path tmp = out.string() + ".partial.mp4";
  const std::string ff = "ffmpeg -loglevel error -y -f rawvideo -pix_fmt bgr24 -s " +
                         std::to_string(kCamW + kPlotW) + "x" + std::to_string(kCamH) +
                         " -r 20 -i - -c:v libx264 -pix_fmt yuv420p -preset veryfast " +
                         shell_quote(tmp.string());
  FfmpegPipe pipe(ff, tmp, out.string() + ".partial.log");

  vio::StereoTracker tracker(vio::FrontendConfig{}, seq.cam0.calib, seq.cam1.calib);
  std::size_t k_est = 0, k_base = 0, k_gt = 0;
  cv::Mat canvas(kCamH, kCamW + kPlotW, CV_8UC3);
  int frames = 0;
  for (std::size_t i = 0; i < seq.cam0.t_ns.size(); ++i) {
    const TimeNs t = seq.cam0.t_ns[i];
    if (t > t_end) break;
    StereoFrame f;
    f.t_ns = t;
    f.index = static_cast<std::int64_t>(i);
    f.left = seq.load_image(0, i);
    f.right = seq.load_image(1, i);
    inj.apply_frame(f);
    const FrameObservations obs = tracker.track(f);
    // Trajectory lines up to t (drawn incrementally, also before the clip starts).
    const std::string fault_text = active_faults(inj, plan, t);
    top.advance(gt, k_gt, t, cv::Scalar(170, 170, 170), 1);
    top.advance(base, k_base, t, cv::Scalar(0, 0, 0), 1);
    top.advance(est, k_est, t, fault_text.empty() ? cv::Scalar(200, 90, 30) : cv::Scalar(0, 0, 255),
                2);
    if (t < t_begin) continue;
    camera_panel(f, obs, ns_to_s(t - t0), fault_text).copyTo(canvas(cv::Rect(0, 0, kCamW, kCamH)));
    top.image().copyTo(canvas(cv::Rect(kCamW, 0, kPlotW, kCamH)));
    const auto label = [&](const std::string& text, int y, const cv::Scalar& c) {
      cv::putText(canvas, text, cv::Point(kCamW + 10, y), cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1);
    };
    label(a.run, 20, cv::Scalar(200, 90, 30));
    label("baseline", 40, cv::Scalar(0, 0, 0));
    label("truth", 60, cv::Scalar(150, 150, 150));
    if (!pipe.write(canvas.data, canvas.total() * 3)) break;
    ++frames;
  }
  pipe.finish(out);
  if (frames == 0) throw RuntimeFailure("demo: no frame between --start and its end");
  fs::rename(tmp, out, ec);
  if (ec) throw RuntimeFailure(out.string() + ": cannot move output into place: " + ec.message());
  std::printf("demo: %d frames written to %s\n", frames, out.c_str());
  return 0;
}

}  // namespace

void add_demo_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("demo", "Write a short teaching video (MP4) of one campaign run");
  auto a = std::make_shared<DemoArgs>();
  cmd->add_option("--campaign", a->campaign, "Campaign output folder (from `vifault campaign`)")
      ->required();
  cmd->add_option("--run", a->run, "Run id as in results.csv")->capture_default_str();
  cmd->add_option("--out", a->out, "Output MP4 file")->required();
  auto* start_opt =
      cmd->add_option("--start", a->start_s,
                      "Start [s from the sequence start] (default: 5 s before the first fault)")
          ->transform(real_in(0.0, 1e6));
  cmd->add_option("--duration", a->duration_s, "Length [s]")
      ->capture_default_str()
      ->transform(real_in(0.0, 1e6, true));
  cmd->add_flag("--force", a->force, "Overwrite an existing --out");
  cmd->callback([a, start_opt, &action] {
    const bool start_given = start_opt->count() > 0;
    action = [a, start_given] { return demo_video(*a, start_given); };
  });
}

}  // namespace vifault::app
