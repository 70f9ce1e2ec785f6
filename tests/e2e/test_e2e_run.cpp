// End-to-end: `vifault run` (the executable) on a short xr_walk sequence with box-room images:
// accuracy, determinism, every fault type with its signature in the VIO's outputs, a missing
// image.
#include <doctest/doctest.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_util.hpp"
#include "e2e/box_room.hpp"
#include "e2e/run_outputs.hpp"
#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/plan.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Runs the vifault executable; returns the exit status, stderr in *err.
int vifault_exe(const std::string& args, std::string* err = nullptr) {
  const test::CliResult r = test::run_cli(VIFAULT_EXE, args);
  if (err) *err = r.err;
  return r.rc;
}

/// The test sequence: 6 s of xr_walk (3 s rest, then walking and looking around), written
/// once per process.
struct Fixture {
  test::TempDir dir{"e2e_seq"};
  fs::path seq;
  std::size_t frames = 0;
  Fixture() {
    sim::SimulateConfig cfg;
    cfg.duration_s = 6.0;
    cfg.seed = 3;
    seq = dir.path / "seq";
    frames = e2e::write_box_room_sequence(seq, cfg).cam0.t_ns.size();
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

double number(const Json& j, const std::string& ptr) {
  const Json& v = j.at(Json::json_pointer(ptr));
  return v.is_number() ? v.get<double>() : std::nan("");
}

/// Rows of estimate.csv (no header) whose 15 state values are all finite.
std::size_t finite_rows(const fs::path& csv, std::size_t* rows) {
  std::ifstream f(csv);
  std::string line;
  std::size_t n = 0, ok = 0;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    ++n;
    std::stringstream s(line);
    std::string cell;
    bool finite = true;
    for (int c = 0; std::getline(s, cell, ','); ++c)
      if (c >= 3 && c < 19 && !std::isfinite(std::strtod(cell.c_str(), nullptr))) finite = false;
    ok += finite;
  }
  *rows = n;
  return ok;
}

}  // namespace

TEST_CASE("slow: vifault run on images: accuracy on a 6 s xr_walk box-room sequence") {
  const Fixture& fx = fixture();
  test::TempDir out("e2e_run");
  const fs::path o = out.path / "run";
  std::string err;
  REQUIRE(vifault_exe("run --in " + fx.seq.string() + " --out " + o.string() + " --eval", &err) ==
          0);
  const Json cfg = load_json_file(o / "config.json");
  CHECK(cfg.at("frontend") == "images");  // auto -> images: the sequence has images
  const Json m = load_json_file(o / "metrics.json");
  const double ate = number(m, "/ate/se3/translation_m/rmse");
  const double rpe = number(m, "/rpe/1s/translation_m/rmse");
  MESSAGE("ATE se3 " << ate * 100 << " cm, RPE 1 s " << rpe * 100 << " cm");
  // Measured 0.5-0.8 cm ATE on this sequence (seeds 1-5 of the noise; docs/vio.md); 3 cm
  // leaves a 4x margin for platform differences and still catches a broken frontend or
  // filter (IMU-only dead reckoning over the 3 s walk drifts by decimetres).
  CHECK(ate < 0.03);
  CHECK(rpe < 0.03);
  CHECK_FALSE(m.at("divergence").at("diverged").get<bool>());
  std::size_t rows = 0;
  CHECK(finite_rows(o / "estimate.csv", &rows) == fx.frames);
  CHECK(rows == fx.frames);
  // Health: one row per frame, frontend columns next to the filter's.
  const std::string health = slurp(o / "health.csv");
  CHECK(health.find("n_obs") != std::string::npos);
  CHECK(health.find("stereo_matched") != std::string::npos);
  const Json t = load_json_file(o / "timing.json");
  for (const char* stage :
       {"image_load", "faults", "frontend_track", "backend", "total", "total_cpu"})
    CHECK(t.at(stage).at("count").get<std::size_t>() == fx.frames);
  // Per frame: the thread's CPU time never exceeds the wall time by more than clock rounding.
  std::size_t timing_rows = 0;
  std::ifstream tc(o / "timing.csv");
  std::string line;
  REQUIRE(std::getline(tc, line));
  CHECK(line == "index,t_ns,image_load_ms,faults_ms,frontend_ms,backend_ms,total_ms,total_cpu_ms");
  while (std::getline(tc, line)) {
    double v[8];
    REQUIRE(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2],
                        &v[3], &v[4], &v[5], &v[6], &v[7]) == 8);
    CHECK(v[0] == static_cast<double>(timing_rows));
    CHECK(std::abs(v[6] - (v[4] + v[5])) <= 2e-4);
    CHECK(v[7] <= v[6] + 0.05);
    ++timing_rows;
  }
  CHECK(timing_rows == fx.frames);
  MESSAGE("total per stereo frame: median " << number(t, "/total/median_ms") << " ms, p99 "
                                            << number(t, "/total/p99_ms") << " ms");
}

TEST_CASE("slow: vifault run on images is deterministic (byte-identical outputs)") {
  const Fixture& fx = fixture();
  test::TempDir out("e2e_det");
  // A stochastic plan inside the 6 s sequence (random drops and pixel noise).
  const fs::path p = out.path / "plan.json";
  write_text_file(p, R"({"seed": 5, "faults": [
    {"id": "rd", "type": "camera_random_drop", "start": {"time_s": 3.5}, "duration": "end",
     "probability": 0.2},
    {"id": "noise", "type": "camera_noise", "start": {"time_s": 4}, "duration": {"frames": 20},
     "sigma": 20}]})");
  for (int k = 0; k < 2; ++k)
    REQUIRE(vifault_exe("run --in " + fx.seq.string() + " --out " +
                        (out.path / ("r" + std::to_string(k))).string() + " --faults " +
                        p.string() + " --eval") == 0);
  for (const char* f :
       {"estimate.tum", "estimate.csv", "health.csv", "metrics.json", "errors.csv", "config.json",
        "fault_events.csv", "fault_summary.json", "fault_plan.json"}) {
    CAPTURE(f);
    const std::string a = slurp(out.path / "r0" / f);
    CHECK(!a.empty());
    CHECK(a == slurp(out.path / "r1" / f));
  }
}

namespace {

constexpr std::int64_t kMs = 1'000'000;         // [ns]
constexpr std::int64_t kImuDtNs = 5 * kMs;      // 200 Hz IMU of the default rig
constexpr std::int64_t kFrameDtNs = 50 * kMs;   // 20 Hz cameras
constexpr double kWindowStartS = 4.0;           // every fault window starts in the walk ...
constexpr double kWindowS = 1.0;                // ... and lasts 1 s (frames 80-99) unless noted
constexpr std::uint32_t kFlagImuGap = 1u << 2;  // vio::kFlagImuGap (health.csv "flags")
constexpr int kLagFrames = 13;  // max_clones: a track's residuals reach the filter up to 13
                                // frames after it was observed (docs/vio.md, Update)

/// One `vifault run` of the per-type test, run on a worker thread.
struct Job {
  Job(std::string n, std::string a, fs::path o)
      : name(std::move(n)), args(std::move(a)), out(std::move(o)) {}
  std::string name, args;
  fs::path out;
  int rc = -1;
  std::string err;
};

void run_jobs(std::vector<Job>& jobs, int parallel) {
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (int w = 0; w < parallel; ++w)
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < jobs.size(); i = next++) {
        Job& j = jobs[i];
        // Output beside the run's folder (<out>.stderr.txt): no shared temporary folders.
        test::CliOptions opt;
        opt.capture = j.out.parent_path();
        opt.tag = j.out.filename().string();
        const test::CliResult r = test::run_cli(VIFAULT_EXE, j.args, opt);
        j.rc = r.rc;
        j.err = r.err;
      }
    });
  for (auto& t : pool) t.join();
}

/// The example plan plans/<type>.json with every window moved to kWindowStartS for kWindowS, at
/// its own severity, except where that severity leaves nothing for the VIO to see on this
/// sequence (each exception says why). `init` is the start the signature needs.
Json signature_plan(const std::string& type, std::string* init) {
  Json plan = load_json_file(fs::path(VIFAULT_PLANS_DIR) / (type + ".json"));
  *init = "truth";
  for (Json& f : plan.at("faults")) {
    f["start"] = {{"time_s", kWindowStartS}};
    f["duration"] = {{"time_s", kWindowS}};
    // The example's 10 % drew no frame of these 20; at 50 % about half drop.
    if (type == "camera_random_drop") f["probability"] = 0.5;
    // The example's 1 % drew no sample of these 200; at 5 % about ten.
    if (type == "imu_spike") f["probability"] = 0.05;
    // The walk turns at up to 0.81 rad/s in the window (|gyro y| peak of the sequence), so the
    // example's 1.5 rad/s never clips; 0.4 rad/s clips the turn (accel limit 16 m/s^2 kept).
    if (type == "imu_saturation") f["gyro_limit"] = 0.4;
    if (type == "imu_bias_step" || type == "imu_bias_drift") {
      // A truth start gives the gyro bias a 1e-5 rad/s sigma (given_init_sigma_bg), so the
      // filter holds it nearly fixed: measured, a 0.02 rad/s step moved the estimate by 1 %
      // in 2 s. A static start (init_sigma_bg 2e-3 rad/s, set at rest in the first 3 s)
      // leaves it free to follow; and the window runs to the end (2 s) to give it time.
      f["duration"] = "end";
      *init = "static";
      // The example's accel step (0.3 m/s^2 along y) is left out: the filter splits it
      // between the accel bias and the tilt, which moves the gyro bias estimate off axis
      // (measured 25 % on x, 15 % on z with it; 39 % on x, <= 6 % on y and z without).
      if (type == "imu_bias_step") f.erase("accel_offset");
    }
  }
  return plan;
}

/// Per frame `k`, `f(k)`, with a message naming the first failing frames (at most 3).
template <typename Pred>
int check_frames(const std::string& what, const std::vector<std::size_t>& frames, Pred f) {
  int bad = 0;
  for (std::size_t k : frames)
    if (!f(k) && ++bad <= 3) FAIL_CHECK(what << ": fails at frame " << k);
  return bad;
}

std::vector<std::size_t> frame_list(const std::set<std::int64_t>& s) {
  return {s.begin(), s.end()};
}

/// Outputs of one run, read back.
struct RunTables {
  e2e::CsvTable health, estimate;
  std::vector<e2e::FaultEvent> events;
  double h(std::size_t k, const char* c) const { return health.num(k, c); }
  double e(std::size_t k, const char* c) const { return estimate.num(k, c); }
};

RunTables read_run(const fs::path& o) {
  RunTables t;
  t.health = e2e::read_csv_table(o / "health.csv");
  t.estimate = e2e::read_csv_table(o / "estimate.csv");
  if (fs::exists(o / "fault_events.csv")) t.events = e2e::read_fault_events(o / "fault_events.csv");
  return t;
}

/// Sum of health column `c` over frames [a, b).
double sum(const RunTables& r, const char* c, std::size_t a, std::size_t b) {
  double s = 0;
  for (std::size_t k = a; k < std::min(b, r.health.size()); ++k) s += r.h(k, c);
  return s;
}

/// Paired comparison of health column `c` between a faulted run and the baseline over frames
/// [a, b), on the frames where both have a visual update (c > 0): returns the fraction of those
/// where the faulted run is higher, and the ratio of the sums in *ratio. The two runs share
/// the images, so without the fault the outputs are identical (fraction 0, ratio 1).
double paired_higher(const RunTables& f, const RunTables& base, const char* c, std::size_t a,
                     std::size_t b, double* ratio) {
  int up = 0, n = 0;
  double sf = 0, sb = 0;
  for (std::size_t k = a; k < std::min(b, f.health.size()); ++k) {
    const double x = f.h(k, c), y = base.h(k, c);
    if (!(x > 0) || !(y > 0)) continue;
    ++n;
    up += x > y;
    sf += x;
    sb += y;
  }
  *ratio = sb > 0 ? sf / sb : 0.0;
  return n > 0 ? double(up) / n : 0.0;
}

/// Checks the signature of `type` where the VIO sees it: run `f` against the baselines from
/// truth (`base`) and from the static start (`base_static`). Frame k of every table is nominal
/// frame k (checked by the caller); t_k are the nominal frame times.
void check_signature(const std::string& type, const RunTables& f, const RunTables& base,
                     const RunTables& base_static, const std::vector<std::int64_t>& t) {
  const std::size_t n = t.size();
  const auto& ev = f.events;
  // Frames of the camera window, from the log (any camera action counts).
  std::set<std::int64_t> window;
  for (const auto& e : ev)
    if (e.stream != "imu") window.insert(e.index);
  const std::vector<std::size_t> win = frame_list(window);
  std::vector<std::size_t> outside;
  for (std::size_t k = 0; k < n; ++k)
    if (!window.count(static_cast<std::int64_t>(k))) outside.push_back(k);
  const bool camera = type.rfind("camera_", 0) == 0;
  if (camera && type != "camera_random_drop") CHECK(win.size() == 20);  // 1 s at 20 Hz
  // IMU window: nominal times of the first and last sample with an event.
  std::int64_t imu_first = 0, imu_last = 0;
  int imu_events = 0;
  for (const auto& e : ev)
    if (e.stream == "imu") {
      if (imu_events++ == 0) imu_first = e.t_ns;
      imu_first = std::min(imu_first, e.t_ns);
      imu_last = std::max(imu_last, e.t_ns);
    }
  // First frame at or after a time.
  auto frame_at = [&](std::int64_t t_ns) {
    std::size_t k = 0;
    while (k < n && t[k] < t_ns) ++k;
    return k;
  };
  // A pixel fault leaves the frames outside its window untouched: the frontend's image
  // statistics there equal the baseline's exactly.
  auto untouched_outside = [&] {
    CHECK(check_frames("image statistics outside the window equal the baseline's", outside,
                       [&](std::size_t k) {
                         for (const char* c : {"mean0", "mean1", "std0", "std1"})
                           if (f.h(k, c) != base.h(k, c)) return false;
                         return true;
                       }) == 0);
  };
  // The visual update collapses after an IMU fault that corrupts the prediction: features no
  // longer fit it (gated, or failing triangulation / reprojection) and few are used. Over the
  // window and the kLagFrames after it (from frame 80 the baseline uses 426 features there
  // and rejects none).
  auto visual_update_collapses = [&](std::size_t a) {
    const std::size_t b = a + 20 + kLagFrames;
    auto rejected = [&](const RunTables& r) {
      return sum(r, "n_gated", a, b) + sum(r, "n_slam_gated", a, b) +
             sum(r, "n_triangulation_failed", a, b) + sum(r, "n_reprojection_failed", a, b);
    };
    const double used = sum(f, "n_used", a, b), used_base = sum(base, "n_used", a, b);
    MESSAGE(type << ": features used " << used << " (baseline " << used_base << "), rejected "
                 << rejected(f) << " (baseline " << rejected(base) << ")");
    // Measured: imu_scale 9 used / 526 rejected, imu_freeze 20 / 459, imu_saturation at
    // 0.4 rad/s 80 / 405. A quarter of the baseline's use and 50 more rejections than it
    // leave a margin of 1.3x-10x on each.
    CHECK(used <= 0.25 * used_base);
    CHECK(rejected(f) >= rejected(base) + 50);
  };

  if (type == "camera_drop") {
    // Blackout (both cameras) and left_lost (cam0) share the window: no images, so no
    // observations and no visual update: the filter propagates on the IMU alone.
    const auto gone = e2e::removed_frames(ev, 0);
    CHECK(gone == e2e::removed_frames(ev, 1));
    CHECK(gone.size() == 20);
    CHECK(check_frames("blackout: no observations, IMU only, both images missing", frame_list(gone),
                       [&](std::size_t k) {
                         return f.h(k, "n_obs") == 0 && f.health.cell(k, "mode") == "imu_only" &&
                                f.h(k, "missing0") == 1 && f.h(k, "missing1") == 1;
                       }) == 0);
    // Outside it observations every frame, the first frame after the blackout included.
    CHECK(check_frames("observations outside the blackout", outside, [&](std::size_t k) {
            return f.h(k, "n_obs") > 0 && f.h(k, "missing0") == 0;
          }) == 0);
  } else if (type == "camera_random_drop") {
    const auto gone = e2e::removed_frames(ev, 0);
    CHECK(gone == e2e::removed_frames(ev, 1));  // the pair drops together (not independent)
    MESSAGE(type << ": " << gone.size() << " of 20 frames dropped");
    CHECK(gone.size() >= 5);  // Binomial(20, 0.5): this fixed seed drew it; < 5 has p = 0.6 %
    CHECK(gone.size() <= 15);
    CHECK(check_frames("dropped: no observations, IMU only", frame_list(gone), [&](std::size_t k) {
            return f.h(k, "n_obs") == 0 && f.health.cell(k, "mode") == "imu_only";
          }) == 0);
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < n; ++k)
      if (!gone.count(static_cast<std::int64_t>(k))) kept.push_back(k);
    CHECK(check_frames("not dropped: observations", kept, [&](std::size_t k) {
            return f.h(k, "n_obs") > 0 && f.h(k, "missing0") == 0 && f.h(k, "missing1") == 0;
          }) == 0);
  } else if (type == "camera_noise") {
    // Independent zero-mean noise of std sigma adds in quadrature to the image's intensity
    // spread: std_out = sqrt(std_in^2 + (0.99984 sigma)^2) (the quantile table's std). The
    // clamp at 0 and 255 (about 1 % of this room's pixels sit at the ends) lowers it: measured
    // 0.10-0.19 grey below. +-0.4 grey resolves sigma to about +-3 grey (no noise: -0.9).
    const double sigma = 10.0 * 0.99984;
    for (const char* c : {"std0", "std1"}) {
      CAPTURE(c);
      CHECK(check_frames("std in quadrature", win, [&](std::size_t k) {
              const double want = std::hypot(base.h(k, c), sigma);
              return std::abs(f.h(k, c) - want) <= 0.4;
            }) == 0);
    }
    untouched_outside();
    // Noisier images, noisier KLT tracks: the residuals of the features observed in the window
    // (their updates come up to kLagFrames later). Measured mean chi2/dof 2.1x the baseline's,
    // higher on 27 of 32 frames; 1.3x still needs a third of that rise.
    double ratio = 0;
    const double higher =
        paired_higher(f, base, "chi2_mean", win.front(), win.back() + kLagFrames, &ratio);
    MESSAGE(type << ": chi2/dof " << ratio << "x the baseline's, higher on " << higher * 100
                 << " % of frames");
    CHECK(ratio >= 1.3);
    CHECK(higher >= 0.65);
  } else if (type == "camera_occlusion") {
    // hand: 30 % of cam0 covered by an opaque disc of grey 20, so the mean falls to
    // 0.7 mean + 0.3 * 20 if the texture under the disc has the image's mean; it differs by
    // the texture's variation at that scale (measured -1.04 .. +1.02 grey over the 20 frames).
    // 3 grey; a 20 % disc would be 10 grey off.
    CHECK(check_frames("cam0 mean under the opaque disc", win, [&](std::size_t k) {
            return std::abs(f.h(k, "mean0") - (0.7 * base.h(k, "mean0") + 0.3 * 20.0)) <= 3.0;
          }) == 0);
    // smudge: 5 % of cam1 blurred, which keeps the mean (measured within 0.1 grey).
    CHECK(check_frames("cam1 mean kept by the blur disc", win, [&](std::size_t k) {
            return std::abs(f.h(k, "mean1") - base.h(k, "mean1")) <= 0.5;
          }) == 0);
    untouched_outside();
    // The disc's rim is a strong edge in cam0 only: features detected on it have no
    // counterpart in cam1 and fail the stereo checks (measured 30-52 per frame, baseline 0).
    CHECK(sum(f, "stereo_rejected", win.front(), win.back() + 1) >=
          sum(base, "stereo_rejected", win.front(), win.back() + 1) + 200);
  } else if (type == "camera_exposure") {
    // gain 2.5, offset 30: every pixel above (250 - 30) / 2.5 = 88 grey saturates; measured
    // 74 % of the pixels saturated (baseline 1 %) and the mean up by 105 grey.
    CHECK(check_frames("saturated and brighter", win, [&](std::size_t k) {
            return f.h(k, "saturated0") >= 0.5 && f.h(k, "saturated1") >= 0.5 &&
                   f.h(k, "mean0") >= base.h(k, "mean0") + 60 &&
                   f.h(k, "mean1") >= base.h(k, "mean1") + 60;
          }) == 0);
    untouched_outside();
  } else if (type == "camera_blur") {
    // Convolution with a normalized non-negative kernel (the motion line and the defocus disc
    // of the two faults, both in the window) can only lower the intensity spread; measured
    // 0.874-0.876 of the baseline's at most. Fewer corners survive it: measured 131 features
    // per frame on average against 200.
    CHECK(check_frames("blur lowers the std", win, [&](std::size_t k) {
            return f.h(k, "std0") < 0.95 * base.h(k, "std0") &&
                   f.h(k, "std1") < 0.95 * base.h(k, "std1");
          }) == 0);
    CHECK(sum(f, "features", win.front(), win.back() + 1) <=
          0.85 * sum(base, "features", win.front(), win.back() + 1));
    untouched_outside();
  } else if (type == "camera_freeze") {
    // The repeated image is flagged frozen (frozen_max_abs_diff 0: identical pixels) and, by
    // default (frozen_as_missing), not used: no observations, IMU only. The renderer's noise
    // makes every real frame differ from the previous one, so no other frame is flagged.
    for (int cam = 0; cam < 2; ++cam) {
      const std::string c = "frozen" + std::to_string(cam);
      const auto frozen = e2e::event_indices(ev, "cam" + std::to_string(cam), "frozen");
      CHECK(frozen.size() == 20);
      for (std::size_t k = 0; k < n; ++k) {
        CAPTURE(k);
        CHECK(f.h(k, c.c_str()) == (frozen.count(static_cast<std::int64_t>(k)) ? 1 : 0));
      }
    }
    CHECK(check_frames("frozen: no observations, IMU only", win, [&](std::size_t k) {
            return f.h(k, "n_obs") == 0 && f.health.cell(k, "mode") == "imu_only";
          }) == 0);
    CHECK(f.h(win.back() + 1, "n_obs") > 0);  // the first fresh frame is used again
  } else if (type == "camera_desync") {
    // cam1 shows the scene one frame (50 ms) earlier. While the head turns, its image moves by
    // pixels against cam0's, off the epipolar lines: the stereo matches are rejected (measured
    // none matched on 16 of the 20 frames; the last 4 fall in a pause of the walk, where the
    // lagged image is nearly the same). Baseline: 200 matched per frame, none rejected.
    const auto lagged = e2e::event_indices(ev, "cam1", "delayed_frames=1");
    CHECK(lagged.size() == 20);
    const std::size_t a = win.front(), b = win.back() + 1;
    const double matched = sum(f, "stereo_matched", a, b),
                 base_matched = sum(base, "stereo_matched", a, b);
    MESSAGE(type << ": stereo matched " << matched << " (baseline " << base_matched
                 << "), rejected " << sum(f, "stereo_rejected", a, b));
    CHECK(matched <= 0.5 * base_matched);
    CHECK(sum(f, "stereo_rejected", a, b) >= 0.25 * base_matched);
  } else if (type == "camera_time_offset" || type == "camera_jitter") {
    // The frame stamps the VIO sees (estimate.csv and health.csv t_ns) are the nominal ones
    // shifted by exactly the offset the log records, and unshifted elsewhere.
    std::map<std::int64_t, std::int64_t> shift;
    for (const auto& e : ev)
      if (e.stream == "cam0" && e.action.rfind("shifted_ns=", 0) == 0)
        shift[e.index] = std::stoll(e.action.substr(11));
    for (std::size_t k = 0; k < n; ++k) {
      CAPTURE(k);
      const auto it = shift.find(static_cast<std::int64_t>(k));
      const std::int64_t d = it == shift.end() ? 0 : it->second;
      CHECK(f.estimate.integer(k, "t_ns") == t[k] + d);
      CHECK(f.health.integer(k, "t_ns") == t[k] + d);
    }
    if (type == "camera_time_offset") {
      CHECK(shift.size() == 20);
      for (const auto& [k, d] : shift) CHECK(d == 10 * kMs);
    } else {
      // sigma 2 ms, clamped to 0.45 of the 50 ms spacing; the sample std of 20 draws lies in
      // 0.5-1.6 sigma with probability > 0.999 (its relative sd is 0.16).
      CHECK(shift.size() >= 18);  // a zero draw is not logged; two of 20 is already unlikely
      double s2 = 0;
      for (const auto& [k, d] : shift) {
        CHECK(std::abs(d) <= 0.45 * kFrameDtNs);
        s2 += double(d) * double(d);
      }
      const double sd_ms = std::sqrt(s2 / 20.0) / kMs;
      MESSAGE(type << ": stamp shifts rms " << sd_ms << " ms (sigma 2 ms)");
      CHECK(sd_ms >= 1.0);
      CHECK(sd_ms <= 3.2);
    }
  } else if (type == "imu_noise") {
    // Not asserted (not visible beyond the statistic's own spread): factor 5 makes the gyro
    // white noise 0.012 rad/s per sample, about 0.2 mrad (0.09 px) of attitude error per frame
    // interval, against 0.12 px innovation rms; measured +12 % innovation rms, higher on 25 of
    // 33 frames. Printed for the record.
    double ratio = 0;
    const double higher = paired_higher(f, base, "innovation_rms_px", 80, 100 + kLagFrames, &ratio);
    MESSAGE(type << ": innovation rms " << ratio << "x the baseline's, higher on " << higher * 100
                 << " % of frames (not asserted)");
    CHECK(imu_events == 200);
  } else if (type == "imu_scale" || type == "imu_freeze" || type == "imu_saturation") {
    // x5 specific force (4 g too much), a repeated sample for 1 s, or a turn clipped at
    // 0.4 rad/s: the propagated pose is off by far more than the features allow.
    if (type == "imu_saturation") CHECK(imu_events >= 20);  // clipped samples (measured 103)
    visual_update_collapses(frame_at(imu_first));
  } else if (type == "imu_spike") {
    // 1 rad/s for 5 ms is 5 mrad (2.3 px) of attitude and 20 m/s^2 is 0.1 m/s of velocity
    // per spike: from the first spike on, residuals jump and features are gated.
    CHECK(imu_events >= 3);  // measured 8
    const std::size_t a = frame_at(imu_first);
    double ratio = 0;
    paired_higher(f, base, "chi2_mean", a, a + 20, &ratio);
    MESSAGE(type << ": " << imu_events << " spikes, chi2/dof " << ratio << "x the baseline's");
    CHECK(ratio >= 5.0);  // measured 49x
    CHECK(sum(f, "n_gated", a, a + 20) + sum(f, "n_slam_gated", a, a + 20) >=
          sum(base, "n_gated", a, a + 20) + sum(base, "n_slam_gated", a, a + 20) + 20);
    // Before the first spike the runs are identical.
    for (std::size_t k = 0; k < a; ++k) CHECK(f.h(k, "chi2_mean") == base.h(k, "chi2_mean"));
  } else if (type == "imu_dropout") {
    // The samples of the window are gone: the spacing between the last sample before and the
    // first after is the window plus one sample spacing (1.005 s), and every frame whose
    // interval falls in the gap more than imu_gap_max_s (25 ms) after the last sample
    // propagates with the constant-velocity fallback (mode imu_fallback, flag 4).
    CHECK(imu_events == 200);
    const std::int64_t before = imu_first - kImuDtNs, after = imu_last + kImuDtNs;
    double gap_max = 0;
    for (std::size_t k = 0; k < n; ++k) {
      CAPTURE(k);
      const bool in_gap = k > 0 && t[k - 1] < after && t[k] - before > 25 * kMs;
      CHECK((f.health.cell(k, "mode") == "imu_fallback") == in_gap);
      CHECK(((static_cast<std::uint32_t>(f.health.integer(k, "flags")) & kFlagImuGap) != 0) ==
            in_gap);
      gap_max = std::max(gap_max, f.h(k, "imu_gap_s"));
    }
    CHECK(gap_max == doctest::Approx(double(after - before) * 1e-9).epsilon(1e-6));
  } else if (type == "imu_time_offset") {
    // The shifted samples come 5 ms early: the first lands on its predecessor's stamp and is
    // removed, and after the last one the stream jumps from (t - 5 ms) to the next unshifted
    // sample: one 10 ms spacing, in the interval of the frame that contains that sample;
    // every other frame sees the nominal 5 ms.
    const auto removed = e2e::event_indices(ev, "imu", "removed_out_of_order");
    CHECK(removed.size() == 1);
    const std::int64_t next_unshifted = imu_last + kImuDtNs;
    for (std::size_t k = 1; k < n; ++k) {
      CAPTURE(k);
      const bool jump = t[k - 1] < next_unshifted && next_unshifted <= t[k];
      CHECK(f.h(k, "imu_gap_s") == doctest::Approx(jump ? 0.010 : 0.005).epsilon(1e-4));
    }
  } else if (type == "imu_jitter") {
    // sigma 0.5 ms per stamp, clamped to 0.45 of the 5 ms spacing: inside the window the
    // largest spacing of a frame interval (10 samples) exceeds 5 ms (all ten spacings <= 5 ms
    // needs the 11 stamps ordered, probability 1/11!) and stays <= 5 + 2 x 2.25 = 9.5 ms.
    // Frames whose interval holds no jittered sample see exactly 5 ms.
    for (std::size_t k = 1; k < n; ++k) {
      CAPTURE(k);
      const double g = f.h(k, "imu_gap_s");
      if (t[k - 1] >= imu_first && t[k] <= imu_last) {
        CHECK(g > 0.005 + 1e-7);
        CHECK(g <= 0.0095 + 1e-7);
      } else if (t[k] + kImuDtNs < imu_first || t[k - 1] > imu_last + kImuDtNs) {
        CHECK(g == doctest::Approx(0.005).epsilon(1e-4));
      }
    }
  } else if (type == "imu_bias_step" || type == "imu_bias_drift") {
    // The gyro bias estimate, against the static baseline's at the last frame (same images and
    // IMU noise, so the difference is the fault's).
    const std::size_t k = n - 1;
    const double d[3] = {f.e(k, "bgx") - base_static.e(k, "bgx"),
                         f.e(k, "bgy") - base_static.e(k, "bgy"),
                         f.e(k, "bgz") - base_static.e(k, "bgz")};
    MESSAGE(type << ": gyro bias estimate moved by " << d[0] << " " << d[1] << " " << d[2]
                 << " rad/s in the 2 s after the fault started");
    if (type == "imu_bias_step") {
      // +0.02 rad/s on x. The filter follows with its bias time constant (random walk
      // 1.9e-5 rad/s/sqrt(s) against the visual attitude information): measured 39 % after
      // 2 s, +-x symmetric within 1 %, the z axis alike (43 %); other axes <= 6 %. At least
      // 20 % on x with the right sign, and x clearly dominant; a truth start (bias held)
      // moves it by 1 %.
      CHECK(d[0] >= 0.2 * 0.02);
      CHECK(d[0] <= 1.2 * 0.02);
      CHECK(std::abs(d[1]) < 0.5 * d[0]);
      CHECK(std::abs(d[2]) < 0.5 * d[0]);
    } else {
      // A ramp of 0.01 rad/s^2 on every axis reaches 0.02 rad/s at the end; the estimate lags
      // it: measured 15-19 % of the final value per axis. At least 5 % on each, positive.
      for (double x : d) CHECK(x >= 0.05 * 0.02);
    }
  } else {
    FAIL_CHECK("no signature check for fault type " << type);
  }
}

}  // namespace

TEST_CASE("slow: every fault type: the run completes and the VIO sees the fault's signature") {
  const Fixture& fx = fixture();
  test::TempDir out("e2e_faults");
  // Two baselines without faults (from truth and from the static start) and one run per type
  // (signature_plan), two at a time.
  const std::string common = "run --in " + fx.seq.string() + " --frontend images --eval --force";
  std::vector<Job> jobs;
  jobs.emplace_back("base", common + " --init truth --out " + (out.path / "base").string(),
                    out.path / "base");
  jobs.emplace_back("base_static",
                    common + " --init static --out " + (out.path / "base_static").string(),
                    out.path / "base_static");
  const std::vector<std::string> types = faults::all_fault_type_names();
  for (const std::string& type : types) {
    std::string init;
    const Json plan = signature_plan(type, &init);
    const fs::path p = out.path / (type + ".json"), o = out.path / type;
    write_text_file(p, plan.dump(2));
    jobs.emplace_back(
        type, common + " --init " + init + " --faults " + p.string() + " --out " + o.string(), o);
  }
  run_jobs(jobs, 2);
  for (const Job& j : jobs) {
    CAPTURE(j.name);
    CAPTURE(j.err);
    REQUIRE(j.rc == 0);
  }
  const RunTables base = read_run(out.path / "base"),
                  base_static = read_run(out.path / "base_static");
  REQUIRE(base.health.size() == fx.frames);
  REQUIRE(base_static.health.size() == fx.frames);
  std::vector<std::int64_t> t;  // nominal frame times
  for (std::size_t k = 0; k < fx.frames; ++k) t.push_back(base.estimate.integer(k, "t_ns"));
  REQUIRE(base_static.health.cell(60, "mode") == "visual_inertial");  // initialized at rest
  int n_types = 0;
  for (const std::string& type : types) {
    CAPTURE(type);
    const fs::path o = out.path / type;
    std::size_t rows = 0;
    CHECK(finite_rows(o / "estimate.csv", &rows) == fx.frames);
    CHECK(rows == fx.frames);
    CHECK(fs::exists(o / "metrics.json"));
    CHECK(fs::exists(o / "fault_plan.json"));
    const RunTables f = read_run(o);
    REQUIRE(f.health.size() == fx.frames);
    REQUIRE(f.estimate.size() == fx.frames);
    for (std::size_t k = 0; k < fx.frames; ++k)
      REQUIRE(f.health.integer(k, "index") == static_cast<long long>(k));
    CHECK(!f.events.empty());  // every signature plan acts on this sequence
    const Json m = load_json_file(o / "metrics.json");
    MESSAGE(type << ": ATE se3 " << number(m, "/ate/se3/translation_m/rmse") * 100 << " cm");
    // No divergence check: imu_scale x5 legitimately drives the estimate off by metres
    // (measured 14 m ATE); the requirement is completion with a finite pose at every frame.
    check_signature(type, f, base, base_static, t);
    ++n_types;
  }
  CHECK(n_types == 20);
}

TEST_CASE("vifault run: a missing image file is an input error (exit 2) naming the file") {
  test::TempDir dir("e2e_missing");
  sim::SimulateConfig cfg;
  cfg.duration_s = 1.0;
  const fs::path seq = dir.path / "seq";
  const Sequence s = e2e::write_box_room_sequence(seq, cfg);
  const fs::path gone = seq / "mav0" / "cam1" / "data" / s.cam1.filenames[7];
  REQUIRE(fs::remove(gone));
  std::string err;
  const fs::path o = dir.path / "run";
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string() + " --eval", &err) == 2);
  CHECK(err.find(gone.filename().string()) != std::string::npos);
  CHECK_FALSE(fs::exists(o));  // nothing committed
  // --frontend simulated does not read images and runs.
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string() +
                    " --frontend simulated --eval") == 0);
  CHECK(fs::exists(o / "metrics.json"));
  CHECK(load_json_file(o / "config.json").at("frontend") == "simulated");
}

TEST_CASE("vifault run: refuses an existing output without --force, bad frontend config keys") {
  test::TempDir dir("e2e_cli");
  sim::SimulateConfig cfg;
  cfg.duration_s = 1.0;
  const fs::path seq = dir.path / "seq";
  e2e::write_box_room_sequence(seq, cfg);
  const fs::path o = dir.path / "run";
  REQUIRE(vifault_exe("run --in " + seq.string() + " --out " + o.string()) == 0);
  CHECK_FALSE(fs::exists(o / "metrics.json"));  // only with --eval
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string()) == 2);
  const fs::path bad = dir.path / "vio.json";
  write_text_file(bad, R"({"frontend": {"max_featurs": 100}})");
  std::string err;
  CHECK(vifault_exe(
            "run --in " + seq.string() + " --out " + o.string() + " --force --vio " + bad.string(),
            &err) == 2);
  CHECK(err.find("max_featurs") != std::string::npos);
}

TEST_CASE(
    "frame store: the same pixels as the PNGs, byte-identical run outputs, bad stores refused") {
  test::TempDir dir("e2e_store");
  sim::SimulateConfig cfg;
  cfg.duration_s = 2.0;
  const fs::path seq = dir.path / "seq";
  e2e::write_box_room_sequence(seq, cfg);
  const Sequence s = read_euroc(seq);
  const fs::path store = dir.path / "frames.store";
  FrameStore::build(s, store);
  {
    const FrameStore fsr(s, store);
    for (std::size_t i : {std::size_t{0}, s.cam0.t_ns.size() / 2, s.cam0.t_ns.size() - 1})
      for (int c = 0; c < 2; ++c)
        CHECK(cv::norm(fsr.image(c, i), s.load_image(c, i), cv::NORM_INF) == 0.0);
    // Into one buffer, image after image, as a run reads them.
    cv::Mat buf;
    for (std::size_t i = 0; i < s.cam0.t_ns.size(); ++i) {
      fsr.copy_image(1, i, buf);
      CHECK(cv::norm(buf, s.load_image(1, i), cv::NORM_INF) == 0.0);
    }
  }
  const fs::path a = dir.path / "png", b = dir.path / "store";
  REQUIRE(vifault_exe("run --in " + seq.string() + " --out " + a.string() +
                      " --init truth --eval") == 0);
  REQUIRE(vifault_exe("run --in " + seq.string() + " --out " + b.string() +
                      " --init truth --eval --frame-store " + store.string()) == 0);
  for (const char* f : {"estimate.csv", "health.csv", "metrics.json"}) {
    CAPTURE(f);
    CHECK(slurp(a / f) == slurp(b / f));
  }
  // A store of another sequence, a truncated one, and garbage: exit 2 naming the store.
  cfg.duration_s = 1.0;
  const fs::path other = dir.path / "other";
  e2e::write_box_room_sequence(other, cfg);
  const fs::path o = dir.path / "bad_run";
  std::string err;
  CHECK(vifault_exe("run --in " + other.string() + " --out " + o.string() + " --frame-store " +
                        store.string(),
                    &err) == 2);
  CHECK(err.find("another sequence") != std::string::npos);
  CHECK_FALSE(fs::exists(o));
  const fs::path cut = dir.path / "cut.store";
  {
    const std::string bytes = slurp(store);
    std::ofstream(cut, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 100));
  }
  CHECK(vifault_exe(
            "run --in " + seq.string() + " --out " + o.string() + " --frame-store " + cut.string(),
            &err) == 2);
  CHECK(err.find("truncated") != std::string::npos);
  const fs::path junk = dir.path / "junk.store";
  write_text_file(junk, std::string(5000, 'x'));
  CHECK(vifault_exe(
            "run --in " + seq.string() + " --out " + o.string() + " --frame-store " + junk.string(),
            &err) == 2);
  CHECK(err.find("bad magic") != std::string::npos);
  CHECK_FALSE(fs::exists(o));
}
