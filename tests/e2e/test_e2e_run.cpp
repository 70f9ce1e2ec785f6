// End-to-end: `vifault run` (the executable) on a short xr_walk sequence with box-room images:
// accuracy, determinism, every fault type, a missing image.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include "e2e/box_room.hpp"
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
  test::TempDir tmp("e2e_log");
  const fs::path log = tmp.path / "stderr.txt";
  const std::string cmd = std::string(VIFAULT_EXE) + " " + args + " >/dev/null 2>" + log.string();
  const int rc = std::system(cmd.c_str());
  if (err) *err = slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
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
  for (const char* stage : {"image_load", "faults", "frontend_track", "backend", "total"})
    CHECK(t.at(stage).at("count").get<std::size_t>() == fx.frames);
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
  for (const char* f : {"estimate.tum", "estimate.csv", "health.csv", "metrics.json", "errors.csv",
                        "config.json", "fault_events.csv", "fault_summary.json", "fault_plan.json"}) {
    CAPTURE(f);
    const std::string a = slurp(out.path / "r0" / f);
    CHECK(!a.empty());
    CHECK(a == slurp(out.path / "r1" / f));
  }
}

TEST_CASE("slow: vifault run completes with every fault type (finite pose at every frame)") {
  const Fixture& fx = fixture();
  test::TempDir out("e2e_faults");
  // Each example plan (plans/<type>.json) with every window moved into the walk (4 s for 1 s),
  // at its own severity.
  int n_types = 0;
  for (const std::string& type : faults::all_fault_type_names()) {
    CAPTURE(type);
    Json plan = load_json_file(fs::path(VIFAULT_PLANS_DIR) / (type + ".json"));
    for (Json& f : plan.at("faults")) {
      f["start"] = {{"time_s", 4.0}};
      f["duration"] = {{"time_s", 1.0}};
    }
    const fs::path p = out.path / (type + ".json");
    write_text_file(p, plan.dump(2));
    const fs::path o = out.path / type;
    std::string err;
    const int rc = vifault_exe(
        "run --in " + fx.seq.string() + " --out " + o.string() + " --faults " + p.string() +
            " --frontend images --init truth --eval --force",
        &err);
    CAPTURE(err);
    REQUIRE(rc == 0);
    std::size_t rows = 0;
    CHECK(finite_rows(o / "estimate.csv", &rows) == fx.frames);
    CHECK(rows == fx.frames);
    CHECK(fs::exists(o / "metrics.json"));
    CHECK(fs::exists(o / "fault_plan.json"));
    const std::string ev = slurp(o / "fault_events.csv");
    // At least one event besides the header, except for faults whose effect depends on
    // chance or on the motion (random drops / spikes at their low example probabilities and
    // saturation limits above this slow walk's rates produced none in this 1 s window).
    const bool conditional =
        type == "camera_random_drop" || type == "imu_spike" || type == "imu_saturation";
    if (!conditional) CHECK(ev.find('\n') + 1 < ev.size());
    const Json m = load_json_file(o / "metrics.json");
    MESSAGE(type << ": ATE se3 " << number(m, "/ate/se3/translation_m/rmse") * 100 << " cm");
    // No divergence check: imu_scale x5 legitimately drives the estimate off by metres
    // (measured 14 m ATE); the requirement is completion with a finite pose at every frame.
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
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string() + " --force --vio " +
                        bad.string(),
                    &err) == 2);
  CHECK(err.find("max_featurs") != std::string::npos);
}

TEST_CASE("frame store: the same pixels as the PNGs, byte-identical run outputs, bad stores refused") {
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
      for (int c = 0; c < 2; ++c) CHECK(cv::norm(fsr.image(c, i), s.load_image(c, i), cv::NORM_INF) == 0.0);
  }
  const fs::path a = dir.path / "png", b = dir.path / "store";
  REQUIRE(vifault_exe("run --in " + seq.string() + " --out " + a.string() + " --init truth --eval") == 0);
  REQUIRE(vifault_exe("run --in " + seq.string() + " --out " + b.string() + " --init truth --eval --frame-store " +
                      store.string()) == 0);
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
  CHECK(vifault_exe("run --in " + other.string() + " --out " + o.string() + " --frame-store " + store.string(), &err) == 2);
  CHECK(err.find("another sequence") != std::string::npos);
  CHECK_FALSE(fs::exists(o));
  const fs::path cut = dir.path / "cut.store";
  {
    const std::string bytes = slurp(store);
    std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 100));
  }
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string() + " --frame-store " + cut.string(), &err) == 2);
  CHECK(err.find("truncated") != std::string::npos);
  const fs::path junk = dir.path / "junk.store";
  write_text_file(junk, std::string(5000, 'x'));
  CHECK(vifault_exe("run --in " + seq.string() + " --out " + o.string() + " --frame-store " + junk.string(), &err) == 2);
  CHECK(err.find("bad magic") != std::string::npos);
  CHECK_FALSE(fs::exists(o));
}
