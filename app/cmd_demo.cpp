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

}  // namespace

void add_demo_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("demo", "Write a short teaching video (MP4) of one campaign run");
  struct Args {
    std::string campaign, run = "duration_camera_drop/50 frames", out;
    double start_s = 0, duration_s = 20;
    bool force = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--campaign", a->campaign, "Campaign output folder (from `vifault campaign`)")->required();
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
    action = [a, start_given] {
      const fs::path camp = a->campaign;
      const fs::path out = a->out;
      std::error_code ec;
      if (fs::is_directory(out, ec))
        throw InputError(out.string() + ": is a folder, expected an MP4 file");
      if (fs::exists(out, ec) && !a->force)
        throw InputError(out.string() + ": already exists (use --force)");
      if (!fs::exists(camp / "sequence.txt"))
        throw InputError(camp.string() + ": not a campaign output folder (no sequence.txt)");
      std::string seq_dir = read_text_file(camp / "sequence.txt");
      while (!seq_dir.empty() && (seq_dir.back() == '\n' || seq_dir.back() == ' '))
        seq_dir.pop_back();
      const Sequence seq = read_euroc(seq_dir);
      if (!seq.has_images) throw InputError(seq_dir + ": the sequence has no images to show");
      const std::string base_name = baseline_dir_name(camp, a->run);
      const std::string name = safe_file_name(a->run);
      const fs::path run_dir = camp / "runs" / name;
      if (!fs::exists(run_dir / "estimate.tum"))
        throw InputError(run_dir.string() + ": no such complete run (see results.csv for run ids)");
      const fs::path plan_file = camp / "plans" / (name + ".json");
      faults::FaultPlan plan = fs::exists(plan_file) ? faults::load_fault_plan(plan_file)
                                                     : faults::parse_fault_plan(Json::parse(R"({"faults": []})"), "empty plan");
      faults::FaultInjector inj = faults::FaultInjector::for_sequence(plan, seq, plan_file.string());

      std::vector<StampedPose> gt;
      for (const auto& g : seq.groundtruth) gt.push_back({g.t_ns, g.T_W_B});
      const auto est = aligned_to(read_tum(run_dir / "estimate.tum"), gt);
      const auto base = aligned_to(read_tum(camp / "runs" / base_name / "estimate.tum"), gt);

      const TimeNs t0 = seq.cam0.t_ns.front();
      double start = a->start_s;
      if (!start_given) {
        start = 0;
        if (!inj.windows().empty())
          start = std::max(0.0, ns_to_s(inj.windows().front().t_start_ns - t0) - 5.0);
      }
      const double length_s = ns_to_s(seq.cam0.t_ns.back() - t0);
      if (start > length_s)
        throw InputError("--start: " + std::to_string(start) +
                         " s is past the end of the sequence (" + std::to_string(length_s) + " s)");
      const TimeNs t_begin = t0 + s_to_ns(start),
                   t_end = t_begin + s_to_ns(std::min(a->duration_s, length_s - start + 1.0));

      // Plot scale: the truth's bounding box with a margin.
      Vec2 lo(1e9, 1e9), hi(-1e9, -1e9);
      for (const auto& g : gt) {
        lo = lo.cwiseMin(g.T.p.head<2>());
        hi = hi.cwiseMax(g.T.p.head<2>());
      }
      lo -= Vec2(1, 1);
      hi += Vec2(1, 1);
      const int W = 752, H = 480, PW = 480;
      const double scale = std::min((PW - 20) / (hi.x() - lo.x()), (H - 60) / (hi.y() - lo.y()));
      auto to_px = [&](const Vec3& p) {
        return cv::Point(static_cast<int>(10 + (p.x() - lo.x()) * scale),
                         static_cast<int>(H - 30 - (p.y() - lo.y()) * scale));
      };

      // The output's folder is made as every output folder is (AtomicOutputDir).
      const fs::path parent = fs::absolute(out).parent_path();
      fs::create_directories(parent, ec);
      if (ec) throw InputError(parent.string() + ": cannot create output folder: " + ec.message());
      const fs::path tmp = out.string() + ".partial.mp4";
      const std::string ff = "ffmpeg -loglevel error -y -f rawvideo -pix_fmt bgr24 -s " +
                             std::to_string(W + PW) + "x" + std::to_string(H) +
                             " -r 20 -i - -c:v libx264 -pix_fmt yuv420p -preset veryfast " +
                             shell_quote(tmp.string());
      FfmpegPipe pipe(ff, tmp, out.string() + ".partial.log");

      vio::StereoTracker tracker(vio::FrontendConfig{}, seq.cam0.calib, seq.cam1.calib);
      std::size_t k_est = 0, k_base = 0, k_gt = 0;
      cv::Mat canvas(H, W + PW, CV_8UC3);
      cv::Mat traj(H, PW, CV_8UC3, cv::Scalar(255, 255, 255));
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
        auto advance = [&](const std::vector<StampedPose>& tr, std::size_t& k, const cv::Scalar& c, int w) {
          while (k + 1 < tr.size() && tr[k + 1].t_ns <= t) {
            if (metrics::is_finite(tr[k].T) && metrics::is_finite(tr[k + 1].T))
              cv::line(traj, to_px(tr[k].T.p), to_px(tr[k + 1].T.p), c, w, cv::LINE_AA);
            ++k;
          }
        };
        bool in_fault = false;
        std::string fault_text;
        for (std::size_t w = 0; w < inj.windows().size(); ++w) {
          const auto& win = inj.windows()[w];
          if (t >= win.t_start_ns && t <= win.t_end_ns) {
            in_fault = true;
            fault_text += (fault_text.empty() ? "" : " + ") + plan.faults[w].id;
          }
        }
        advance(gt, k_gt, cv::Scalar(170, 170, 170), 1);
        advance(base, k_base, cv::Scalar(0, 0, 0), 1);
        advance(est, k_est, in_fault ? cv::Scalar(0, 0, 255) : cv::Scalar(200, 90, 30), 2);
        if (t < t_begin) continue;

        cv::Mat left;
        if (f.left.empty()) {
          left = cv::Mat(H, W, CV_8UC3, cv::Scalar(40, 0, 0));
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
        std::snprintf(buf, sizeof buf, "t = %.2f s   features %zu", ns_to_s(t - t0), obs.obs.size());
        cv::putText(left, buf, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 255, 255), 2);
        if (in_fault)
          cv::putText(left, "FAULT: " + fault_text, cv::Point(10, 52), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                      cv::Scalar(0, 0, 255), 2);
        left.copyTo(canvas(cv::Rect(0, 0, W, H)));
        traj.copyTo(canvas(cv::Rect(W, 0, PW, H)));
        cv::putText(canvas, a->run, cv::Point(W + 10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(200, 90, 30), 1);
        cv::putText(canvas, "baseline", cv::Point(W + 10, 40), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1);
        cv::putText(canvas, "truth", cv::Point(W + 10, 60), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(150, 150, 150), 1);
        if (!pipe.write(canvas.data, canvas.total() * 3)) break;
        ++frames;
      }
      pipe.finish(out);
      if (frames == 0) throw RuntimeFailure("demo: no frame between --start and its end");
      fs::rename(tmp, out, ec);
      if (ec)
        throw RuntimeFailure(out.string() + ": cannot move output into place: " + ec.message());
      std::printf("demo: %d frames written to %s\n", frames, out.c_str());
      return 0;
    };
  });
}

}  // namespace vifault::app
