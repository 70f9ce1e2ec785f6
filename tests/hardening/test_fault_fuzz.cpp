// Fault fuzzing: random fault plans (random windows and severities, up to four faults at once)
// through `vifault run --init truth --faults PLAN`, on
//  - a 6 s sequence without images and the simulated feature tracks (200 plans, all 20 types;
//    there the six pixel faults are only logged), and
//  - a short sequence rendered by the real renderer (`vifault simulate --trajectory circle`)
//    through the image frontend, where the pixel faults change what the KLT tracker sees
//    (30 plans on 4 s; a 3-plan, 2 s case that the sanitizer build runs too).
// Every run must complete: exit 0 with a finite pose at every nominal camera timestamp, or a
// divergence the filter flags itself (health flag kFlagDiverged); never a crash, a hang (time
// limit per run) or an uncaught error. On images, the frontend must also report exactly the
// camera frames the fault log removed as missing, with no observations without the left one.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "e2e/run_outputs.hpp"
#include "hardening_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/plan.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

constexpr double kCameraHz = 20.0;  // the default rig (configs/simulate_default.json)
constexpr double kImuHz = 200.0;
constexpr std::uint32_t kFlagDiverged = 1u << 7;  // vio::kFlagDiverged (health.csv "flags")

Json vec3(Rng& r, double mag) {
  return Json::array({r.uniform(-mag, mag), r.uniform(-mag, mag), r.uniform(-mag, mag)});
}

/// One random fault of `type` whose window lies inside a sequence of `duration_s`.
Json random_fault(Rng& r, const std::string& type, int k, double duration_s) {
  const bool camera = type.rfind("camera_", 0) == 0;
  Json f = {{"id", "f" + std::to_string(k)}, {"type", type}};
  // Window: start by time, frame or sample; duration by count, time or to the end.
  const double t0 = r.uniform(0.0, duration_s - 1.0);
  switch (r.uniform_int(3)) {
    case 0:
      f["start"] = {{"time_s", t0}};
      break;
    case 1:
      f["start"] = camera ? Json{{"frame", static_cast<int>(t0 * kCameraHz)}}
                          : Json{{"sample", static_cast<int>(t0 * kImuHz)}};
      break;
    default:
      f["start"] = {{"time_s", std::floor(t0 * 10.0) / 10.0}};
      break;
  }
  const double room_s = duration_s - t0 - 0.2;  // stays inside the last frame / sample
  switch (r.uniform_int(3)) {
    case 0:
      f["duration"] = "end";
      break;
    case 1:
      f["duration"] = {{"time_s", r.uniform(0.05, std::max(0.06, room_s))}};
      break;
    default: {
      const int n = 1 + static_cast<int>(r.uniform(0.0, std::max(1.0, room_s)) *
                                         (camera ? kCameraHz : kImuHz));
      f["duration"] = camera ? Json{{"frames", n}} : Json{{"samples", n}};
    }
  }
  if (f["duration"].is_object() && f["duration"].contains("time_s") &&
      f["duration"]["time_s"].get<double>() > room_s)
    f["duration"] = "end";
  f["seed"] = r.uniform_int(1000);
  // Severities inside each type's valid range (docs/faults.md), from mild to extreme.
  if (type == "camera_drop") {
    if (r.bernoulli(0.3)) f["streams"] = Json::array({r.bernoulli(0.5) ? "cam0" : "cam1"});
  } else if (type == "camera_random_drop") {
    f["probability"] = r.uniform(0.0, 1.0);
    f["independent"] = r.bernoulli(0.5);
  } else if (type == "camera_noise") {
    f["sigma"] = r.uniform(0.0, 80.0);
  } else if (type == "camera_occlusion") {
    f["fraction"] = r.uniform(0.01, 1.0);
    f["blobs"] = 1 + static_cast<int>(r.uniform_int(4));
    f["mode"] = r.bernoulli(0.5) ? "opaque" : "blur";
    f["per_frame"] = r.bernoulli(0.5);
  } else if (type == "camera_exposure") {
    f["gain"] = r.uniform(0.0, 5.0);
    f["offset"] = r.uniform(-100.0, 100.0);
  } else if (type == "camera_blur") {
    f["kernel"] = r.bernoulli(0.5) ? "motion" : "defocus";
    f["length_px"] = r.uniform(1.0, 30.0);
    f["radius_px"] = r.uniform(0.5, 8.0);
  } else if (type == "camera_freeze") {
  } else if (type == "camera_desync") {
    f["lag_frames"] = 1 + static_cast<int>(r.uniform_int(5));
    f["streams"] = Json::array({r.bernoulli(0.5) ? "cam0" : "cam1"});
  } else if (type == "camera_time_offset") {
    f["offset_s"] = r.uniform(-0.2, 0.2);
  } else if (type == "camera_jitter") {
    f["sigma_s"] = r.uniform(0.0, 0.02);
  } else if (type == "imu_noise") {
    f["factor"] = r.uniform(1.0, 50.0);
  } else if (type == "imu_scale") {
    f["factor"] = r.uniform(0.0, 5.0);
  } else if (type == "imu_dropout") {
  } else if (type == "imu_bias_drift") {
    f["gyro_rate"] = vec3(r, 0.05);
    f["accel_rate"] = vec3(r, 0.5);
  } else if (type == "imu_saturation") {
    f["gyro_limit"] = r.uniform(0.1, 5.0);
    f["accel_limit"] = r.uniform(2.0, 30.0);
  } else if (type == "imu_spike") {
    f["probability"] = r.uniform(0.0, 0.2);
    f["gyro_magnitude"] = r.uniform(0.0, 10.0);
    f["accel_magnitude"] = r.uniform(0.0, 100.0);
  } else if (type == "imu_freeze") {
  } else if (type == "imu_bias_step") {
    f["gyro_offset"] = vec3(r, 0.1);
    f["accel_offset"] = vec3(r, 1.0);
  } else if (type == "imu_time_offset") {
    f["offset_s"] = r.uniform(-0.05, 0.05);
  } else if (type == "imu_jitter") {
    f["sigma_s"] = r.uniform(0.0, 0.003);
  }
  return f;
}

std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream s(line);
  std::string x;
  while (std::getline(s, x, ',')) f.push_back(x);
  return f;
}

std::vector<std::string> data_lines(const fs::path& file) {
  std::vector<std::string> out;
  std::istringstream in(read_text_file(file));
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') out.push_back(line);
  return out;
}

/// The six fault types that change pixels (FaultSpec::is_pixel) and the event action each
/// logs for a frame it changed.
const std::map<std::string, std::string>& pixel_fault_actions() {
  static const std::map<std::string, std::string> m = {
      {"camera_noise", "noise"},       {"camera_occlusion", "occluded"},
      {"camera_exposure", "exposure"}, {"camera_blur", "blurred"},
      {"camera_freeze", "frozen"},     {"camera_desync", "delayed_frames="}};
  return m;
}

/// Writes plan i to dir/planI.json and runs `vifault run --in SEQ <args(i)> --faults planI.json
/// --out dir/runI` for every plan, `jobs` at a time.
std::vector<Result> run_plans(const fs::path& dir, const fs::path& seq,
                              const std::vector<std::string>& plans,
                              const std::function<std::string(int)>& args, int timeout_s,
                              int jobs = 4) {
  const int n = static_cast<int>(plans.size());
  for (int i = 0; i < n; ++i)
    write_text_file(dir / ("plan" + std::to_string(i) + ".json"),
                    plans[static_cast<std::size_t>(i)] + "\n");
  std::vector<Result> results(plans.size());
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j)
    pool.emplace_back([&] {
      for (int i = next++; i < n; i = next++)
        results[static_cast<std::size_t>(i)] =
            run_vifault("run --in " + q(seq.string()) + " " + args(i) + " --init truth --faults " +
                            q((dir / ("plan" + std::to_string(i) + ".json")).string()) + " --out " +
                            q((dir / ("run" + std::to_string(i))).string()),
                        dir, timeout_s, "ff" + std::to_string(i));
    });
  for (auto& t : pool) t.join();
  return results;
}

struct Tally {
  int completed = 0, diverged = 0, failures = 0, rejected_plans = 0;
  std::set<std::string> pixel_types_applied;  ///< pixel faults that changed a frame somewhere
  int frames_removed = 0;                     ///< camera images the fault logs removed
};

/// Checks the runs of `plans` (outputs in dir/runI) against the contract in the file comment;
/// with `images`, also the frontend's missing-frame report against the fault log.
Tally check_runs(const fs::path& dir, const std::vector<std::string>& plans,
                 const std::vector<Result>& results, std::size_t n_frames, bool images) {
  Tally tally;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    const Result& r = results[i];
    const fs::path out = dir / ("run" + std::to_string(i));
    INFO("run " << i << " plan: " << plans[i]);
    if (r.rc == 2 && count_error_lines(r.err) == 1 && r.err.find("plan") != std::string::npos) {
      // A plan the generator got wrong for this sequence is an input error, never a crash.
      ++tally.rejected_plans;
      MESSAGE("plan rejected (exit 2): " << r.err);
      continue;
    }
    if (r.rc != 0) {
      ++tally.failures;
      FAIL_CHECK("run failed, exit " << r.rc << " (124 = hang, -1 = signal): " << r.err);
      continue;
    }
    // One estimate row per nominal camera frame; each finite, or the filter flagged divergence.
    const auto est = data_lines(out / "estimate.csv");
    const auto health = data_lines(out / "health.csv");
    const std::string hh = read_text_file(out / "health.csv");
    const auto header = csv_fields(hh.substr(0, hh.find('\n')));
    std::size_t flags_col = header.size();
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == "flags") flags_col = c;
    REQUIRE(flags_col < header.size());
    bool ok = est.size() == n_frames && health.size() == n_frames;
    bool flagged = false;
    for (std::size_t k = 0; ok && k < est.size(); ++k) {
      const auto e = csv_fields(est[k]);
      ok = e.size() >= 10;
      bool finite = true;
      for (std::size_t c = 3; c < 10 && ok; ++c)
        finite = finite && std::isfinite(std::strtod(e[c].c_str(), nullptr));
      const auto h = csv_fields(health[k]);
      ok = ok && h.size() > flags_col;
      if (ok && (std::strtoul(h[flags_col].c_str(), nullptr, 10) & kFlagDiverged)) flagged = true;
      if (!finite && !flagged) ok = false;
    }
    if (!ok) {
      ++tally.failures;
      FAIL_CHECK("run " << i << ": " << est.size() << " estimate rows for " << n_frames
                        << " frames, or a non-finite pose without a divergence flag");
      continue;
    }
    if (images) {
      // The frontend saw the faulted stream: an image is missing exactly where the log says a
      // fault removed it (drops, desync without a delayed frame, time faults reordering), and
      // a frame without its left image carries no observations (the tracker tracks on the
      // left image; the right one only adds stereo matches). Pixel faults never remove one.
      const auto ev = e2e::read_fault_events(out / "fault_events.csv");
      const e2e::CsvTable h = e2e::read_csv_table(out / "health.csv");
      const std::set<std::int64_t> gone[2] = {e2e::removed_frames(ev, 0),
                                              e2e::removed_frames(ev, 1)};
      tally.frames_removed += static_cast<int>(gone[0].size() + gone[1].size());
      int mismatches = 0;
      for (std::size_t k = 0; k < h.size(); ++k) {
        const std::int64_t idx = h.integer(k, "index");
        const bool g0 = gone[0].count(idx) > 0, g1 = gone[1].count(idx) > 0;
        if ((h.integer(k, "missing0") != 0) != g0 || (h.integer(k, "missing1") != 0) != g1 ||
            (g0 && h.integer(k, "n_obs") != 0)) {
          if (++mismatches <= 3)
            FAIL_CHECK("run " << i << " frame " << idx << ": removed by the log cam0 " << g0
                              << " cam1 " << g1 << ", frontend missing0 " << h.cell(k, "missing0")
                              << " missing1 " << h.cell(k, "missing1") << ", n_obs "
                              << h.cell(k, "n_obs"));
        }
      }
      if (mismatches > 0) {
        ++tally.failures;
        continue;
      }
      for (const auto& e : ev) {
        const auto it = pixel_fault_actions().find(e.type);
        if (e.stream != "imu" && it != pixel_fault_actions().end() &&
            e.action.rfind(it->second, 0) == 0)
          tally.pixel_types_applied.insert(e.type);
      }
    }
    ++tally.completed;
    if (flagged) ++tally.diverged;
  }
  return tally;
}

/// Renders a circle-trajectory sequence with the real renderer (`vifault simulate`, which moves
/// from the first frame: every fault window falls on a moving camera) and decodes it once into
/// a frame store. Returns the number of camera frames.
std::size_t render_sequence(const fs::path& dir, const fs::path& seq, double duration_s,
                            const fs::path& store, int timeout_s) {
  char dur[32];
  std::snprintf(dur, sizeof dur, "%g", duration_s);
  const auto t = std::chrono::steady_clock::now();
  const Result r = run_vifault("simulate --trajectory circle --duration " + std::string(dur) +
                                   " --seed 3 --out " + q(seq.string()),
                               dir, timeout_s, "simulate");
  REQUIRE_MESSAGE(r.rc == 0, r.err);
  FrameStore::build(read_euroc(seq), store);
  MESSAGE("rendered " << duration_s << " s and built the frame store in "
                      << std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count()
                      << " s");
  return data_lines(seq / "mav0/cam0/data.csv").size();
}

/// Plans for the image frontend. Each leads with `lead` = ceil(6 / n_plans) pixel faults, taken
/// in turn from the six (so the plans cover all six), then up to three more faults, each a
/// pixel fault with probability 1/2, else any of the 20 types.
std::vector<std::string> image_plans(Rng& rng, int n_plans, double duration_s,
                                     std::set<std::string>* types_used, int* multi_pixel) {
  const std::vector<std::string> types = faults::all_fault_type_names();
  std::vector<std::string> pixel;
  for (const auto& [t, action] : pixel_fault_actions()) pixel.push_back(t);
  std::vector<std::string> plans;
  *multi_pixel = 0;
  const int n_types = static_cast<int>(pixel.size());
  const int lead = (n_types + n_plans - 1) / n_plans;
  for (int i = 0; i < n_plans; ++i) {
    Json plan = {{"seed", rng.uniform_int(100000)}, {"faults", Json::array()}};
    const int n = lead + static_cast<int>(rng.uniform_int(4));
    int n_pixel = 0;
    for (int k = 0; k < n; ++k) {
      const std::string& t = k < lead ? pixel[static_cast<std::size_t>((lead * i + k) % n_types)]
                             : rng.bernoulli(0.5) ? pixel[rng.uniform_int(pixel.size())]
                                                  : types[rng.uniform_int(types.size())];
      types_used->insert(t);
      n_pixel += pixel_fault_actions().count(t) > 0;
      plan["faults"].push_back(random_fault(rng, t, k, duration_s));
    }
    *multi_pixel += n_pixel >= 2;
    plans.push_back(plan.dump());
  }
  return plans;
}

/// Renders `duration_s` of images, runs `n_plans` random plans through the image frontend and
/// checks them; `timeout_s` per run.
void fuzz_images(const char* tag, double duration_s, int n_plans, std::uint64_t seed,
                 int timeout_s) {
  test::TempDir d(tag);
  const fs::path seq = d.path / "seq", store = d.path / "frames.store";
  const std::size_t n_frames = render_sequence(d.path, seq, duration_s, store, 600);
  REQUIRE(n_frames == static_cast<std::size_t>(std::lround(duration_s * kCameraHz)) + 1);
  Rng rng(seed);
  std::set<std::string> types_used;
  int multi_pixel = 0;
  const std::vector<std::string> plans =
      image_plans(rng, n_plans, duration_s, &types_used, &multi_pixel);
  // Two of three runs map the frame store (what campaigns do), every third decodes the PNGs.
  const auto t = std::chrono::steady_clock::now();
  const std::vector<Result> results = run_plans(
      d.path, seq, plans,
      [&](int i) {
        return "--frontend images" +
               (i % 3 == 0 ? std::string() : " --frame-store " + q(store.string()));
      },
      timeout_s, 2);
  const double runs_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  const Tally tally = check_runs(d.path, plans, results, n_frames, true);
  MESSAGE("fault fuzzing on images ("
          << duration_s << " s, " << n_frames << " frames): runs " << n_plans << " in " << runs_s
          << " s, completed " << tally.completed << " (diverged-flagged " << tally.diverged
          << "), plans rejected " << tally.rejected_plans << ", failures " << tally.failures
          << ", images removed " << tally.frames_removed << ", plans with >= 2 pixel faults "
          << multi_pixel << ", fault types used " << types_used.size());
  CHECK(tally.failures == 0);
  CHECK(tally.completed + tally.rejected_plans == n_plans);
  CHECK(tally.rejected_plans <= n_plans / 10);
  // Every pixel fault type was drawn and changed at least one frame that the frontend tracked.
  for (const auto& entry : pixel_fault_actions()) {
    const std::string& type = entry.first;  // not a structured binding: CAPTURE is a lambda
    CAPTURE(type);
    CHECK(types_used.count(type) == 1);
    CHECK(tally.pixel_types_applied.count(type) == 1);
  }
  CHECK(multi_pixel >= 1);
}

}  // namespace

TEST_CASE(
    "slow: fault fuzzing: 200 random fault plans on simulated tracks, every run completes or flags "
    "divergence") {
  test::TempDir d("hard_ffuzz");
  const fs::path seq = d.path / "seq";
  constexpr double kDurationS = 6.0;
  {
    const Result r =
        run_vifault("simulate --no-images --duration 6 --seed 3 --out " + q(seq.string()), d.path);
    REQUIRE_MESSAGE(r.rc == 0, r.err);
  }
  const std::size_t n_frames = data_lines(seq / "mav0/cam0/data.csv").size();
  REQUIRE(n_frames == 121);
  const std::vector<std::string> types = faults::all_fault_type_names();
  REQUIRE(types.size() == 20);
  // Plans first (one seeded generator, so the set is reproducible), then the runs in parallel.
  Rng rng(20261213);
  const int kRuns = 200;
  std::vector<std::string> plans;
  std::set<std::string> types_used;
  for (int i = 0; i < kRuns; ++i) {
    Json plan = {{"seed", rng.uniform_int(100000)}, {"faults", Json::array()}};
    const int n = 1 + static_cast<int>(rng.uniform_int(4));
    for (int k = 0; k < n; ++k) {
      const std::string& t = types[rng.uniform_int(types.size())];
      types_used.insert(t);
      plan["faults"].push_back(random_fault(rng, t, k, kDurationS));
    }
    plans.push_back(plan.dump());
  }
  const std::vector<Result> results = run_plans(
      d.path, seq, plans, [](int) { return std::string("--frontend simulated"); }, 60);
  const Tally tally = check_runs(d.path, plans, results, n_frames, false);
  MESSAGE("fault fuzzing: runs " << kRuns << ", completed " << tally.completed
                                 << " (diverged-flagged " << tally.diverged << "), plans rejected "
                                 << tally.rejected_plans << ", failures " << tally.failures
                                 << ", fault types used " << types_used.size());
  CHECK(tally.failures == 0);
  CHECK(types_used.size() == 20);
  CHECK(tally.completed + tally.rejected_plans == kRuns);
  CHECK(tally.rejected_plans <= kRuns / 10);
}

TEST_CASE("slow: fault fuzzing on rendered images: 30 random plans through the image frontend") {
  fuzz_images("hard_ffuzz_img", 4.0, 30, 20260611, 120);
}

// The same on 2 s and 3 plans (still every pixel fault type, two per plan), short enough for
// the sanitizer build, which skips the `slow:` cases.
TEST_CASE("fault fuzzing on rendered images (short): 3 random plans on 2 s") {
  fuzz_images("hard_ffuzz_img_short", 2.0, 3, 20260612, 300);
}
