// Fault fuzzing: random fault plans (all 20 types, random windows and severities, up to four at
// once) on a 6 s simulated sequence, through `vifault run --frontend simulated --faults PLAN`.
// Every run must complete: exit 0 with a finite pose at every nominal camera timestamp, or a
// divergence the filter flags itself (health flag kFlagDiverged); never a crash, a hang (60 s
// limit per run) or an uncaught error.
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <thread>

#include "hardening_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/faults/plan.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

constexpr double kDurationS = 6.0;
constexpr std::uint32_t kFlagDiverged = 1u << 7;  // vio::kFlagDiverged (health.csv "flags")

Json vec3(Rng& r, double mag) { return Json::array({r.uniform(-mag, mag), r.uniform(-mag, mag), r.uniform(-mag, mag)}); }

/// One random fault of `type` whose window lies inside the 6 s sequence.
Json random_fault(Rng& r, const std::string& type, int k) {
  const bool camera = type.rfind("camera_", 0) == 0;
  Json f = {{"id", "f" + std::to_string(k)}, {"type", type}};
  // Window: start by time, frame or sample; duration by count, time or to the end.
  const double t0 = r.uniform(0.0, 5.0);
  switch (r.uniform_int(3)) {
    case 0: f["start"] = {{"time_s", t0}}; break;
    case 1:
      f["start"] = camera ? Json{{"frame", static_cast<int>(t0 * 20.0)}} : Json{{"sample", static_cast<int>(t0 * 200.0)}};
      break;
    default: f["start"] = {{"time_s", std::floor(t0 * 10.0) / 10.0}}; break;
  }
  const double room_s = kDurationS - t0 - 0.2;  // stays inside the last frame / sample
  switch (r.uniform_int(3)) {
    case 0: f["duration"] = "end"; break;
    case 1: f["duration"] = {{"time_s", r.uniform(0.05, std::max(0.06, room_s))}}; break;
    default: {
      const int n = 1 + static_cast<int>(r.uniform(0.0, std::max(1.0, room_s)) * (camera ? 20.0 : 200.0));
      f["duration"] = camera ? Json{{"frames", n}} : Json{{"samples", n}};
    }
  }
  if (f["duration"].is_object() && f["duration"].contains("time_s") && f["duration"]["time_s"].get<double>() > room_s)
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

}  // namespace

TEST_CASE("slow: fault fuzzing: 200 random fault plans, every run completes or flags divergence") {
  test::TempDir d("hard_ffuzz");
  const fs::path seq = d.path / "seq";
  {
    const Result r = run_vifault("simulate --no-images --duration 6 --seed 3 --out " + q(seq.string()), d.path);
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
      plan["faults"].push_back(random_fault(rng, t, k));
    }
    plans.push_back(plan.dump());
    write_text_file(d.path / ("plan" + std::to_string(i) + ".json"), plans.back() + "\n");
  }
  auto out_of = [&](int i) { return d.path / ("run" + std::to_string(i)); };
  std::vector<Result> results(static_cast<std::size_t>(kRuns));
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int j = 0; j < 4; ++j)
    pool.emplace_back([&] {
      for (int i = next++; i < kRuns; i = next++)
        results[static_cast<std::size_t>(i)] = run_vifault(
            "run --in " + q(seq.string()) + " --frontend simulated --init truth --faults " +
                q((d.path / ("plan" + std::to_string(i) + ".json")).string()) + " --out " + q(out_of(i).string()),
            d.path, 60, "ff" + std::to_string(i));
    });
  for (auto& t : pool) t.join();

  int completed = 0, diverged = 0, failures = 0, rejected_plans = 0;
  for (int i = 0; i < kRuns; ++i) {
    const Result& r = results[static_cast<std::size_t>(i)];
    const fs::path out = out_of(i);
    INFO("run " << i << " plan: " << plans[static_cast<std::size_t>(i)]);
    if (r.rc == 2 && count_error_lines(r.err) == 1 && r.err.find("plan") != std::string::npos) {
      // A plan the generator got wrong for this sequence is an input error, never a crash.
      ++rejected_plans;
      MESSAGE("plan rejected (exit 2): " << r.err);
      continue;
    }
    if (r.rc != 0) {
      ++failures;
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
      for (std::size_t c = 3; c < 10 && ok; ++c) finite = finite && std::isfinite(std::strtod(e[c].c_str(), nullptr));
      const auto h = csv_fields(health[k]);
      ok = ok && h.size() > flags_col;
      if (ok && (std::strtoul(h[flags_col].c_str(), nullptr, 10) & kFlagDiverged)) flagged = true;
      if (!finite && !flagged) ok = false;
    }
    if (!ok) {
      ++failures;
      FAIL_CHECK("run " << i << ": " << est.size() << " estimate rows for " << n_frames
                        << " frames, or a non-finite pose without a divergence flag");
      continue;
    }
    ++completed;
    if (flagged) ++diverged;
  }
  MESSAGE("fault fuzzing: runs " << kRuns << ", completed " << completed << " (diverged-flagged "
                                 << diverged << "), plans rejected " << rejected_plans << ", failures "
                                 << failures << ", fault types used " << types_used.size());
  CHECK(failures == 0);
  CHECK(types_used.size() == 20);
  CHECK(completed + rejected_plans == kRuns);
  CHECK(rejected_plans <= kRuns / 10);
}
