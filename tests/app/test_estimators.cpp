// External estimators (docs/estimators.md): the estimator file contract, `vifault run
// --estimator` (our own MSCKF through estimators/vifault.json gives the internal path's numbers
// byte for byte), what a failing estimator gets (crash, hang, silence, garbage, memory), the
// hard-linked faulted folder, campaigns over several estimators, and the Kalibr export.
#include <doctest/doctest.h>
#include <sys/stat.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "test_util.hpp"
#include "vifault/app/estimator.hpp"
#include "vifault/app/kalibr.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/rig.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const std::string kExe = VIFAULT_EXE;

int sh(const std::string& cmd) { return test::shell_status(cmd); }

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every regular file under `dir` (relative path -> content), to prove a tree unchanged.
std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = file_text(e.path());
  return m;
}

// A short rendered sequence, made once per test run (about 10 s).
const fs::path& rendered_sequence() {
  static test::TempDir dir("est_seq");
  static const fs::path seq = [] {
    const fs::path p = dir.path / "seq";
    REQUIRE(sh(kExe + " simulate --duration 5 --out " + p.string() + " > /dev/null 2>&1") == 0);
    return p;
  }();
  return seq;
}

// A plan that changes pixels (noise, a freeze, a delayed camera) and the IMU, without removing
// frames: the in-process path and a EuRoC folder then hold the same frames.
const char* kPlan = R"({"seed": 3, "faults": [
  {"id": "n", "type": "camera_noise", "start": {"time_s": 1.5}, "duration": {"time_s": 0.5}, "sigma": 8},
  {"id": "f", "type": "camera_freeze", "start": {"time_s": 2.5}, "duration": {"time_s": 0.3}},
  {"id": "s", "type": "camera_desync", "streams": ["cam1"], "start": {"time_s": 3.2}, "duration": {"time_s": 0.3}, "lag_frames": 2},
  {"id": "i", "type": "imu_noise", "start": {"time_s": 3.0}, "duration": {"time_s": 1.0}, "factor": 5}]})";

void write(const fs::path& p, const std::string& s) {
  std::ofstream o(p);
  o << s;
}

// metrics.json without the sections only one path has (NEES from the filter's covariance and
// the score of its fault monitors' detections; the estimator's status).
std::string comparable_metrics(const fs::path& file) {
  Json j = load_json_file(file);
  // Our filter's own sections (from its state and health, not from the trajectory).
  j.erase("nees");
  j.erase("initialization");
  j.erase("detection");
  j.erase("estimator");
  return j.dump(2);
}

}  // namespace

TEST_CASE("estimator files: the documented example parses; bad keys are errors naming the key") {
  const Json ok = Json::parse(R"({"name": "crash", "command": ["/bin/sh", "-c", "exit 3"],
      "trajectory": "est.tum", "format": "tum", "timeout_s": 30})");
  const app::EstimatorSpec e = app::parse_estimator(ok, "crash.json");
  CHECK(e.name == "crash");
  CHECK(e.command.size() == 3);
  CHECK(e.format == "tum");
  CHECK(e.frame == "body");
  CHECK(e.timeout_s == 30.0);
  CHECK_FALSE(e.internal);
  auto error_of = [](const std::string& text) {
    try {
      app::parse_estimator(Json::parse(text), "bad.json");
    } catch (const InputError& err) {
      return std::string(err.what());
    }
    return std::string("no error");
  };
  CHECK(error_of(R"({"name": "x", "command": ["a"], "trajectory": "t", "colour": 1})")
            .find("colour") != std::string::npos);
  CHECK(error_of(R"({"name": "x", "command": [], "trajectory": "t"})").find("command") !=
        std::string::npos);
  CHECK(error_of(R"({"name": "x", "command": ["a"], "trajectory": "t", "format": "kitti"})")
            .find("format") != std::string::npos);
  CHECK(error_of(R"({"name": "x", "command": ["a"], "trajectory": "../t"})")
            .find("trajectory") != std::string::npos);
  CHECK(error_of(R"({"name": "x", "command": ["a"], "trajectory": "t", "timeout_s": -1})")
            .find("timeout_s") != std::string::npos);
  CHECK(error_of(R"({"name": "a b", "command": ["a"], "trajectory": "t"})").find("name") !=
        std::string::npos);
  // The shipped ones load by name; an unknown name is an error naming what was looked for.
  CHECK(app::load_estimator("vifault").name == "vifault");
  CHECK(app::load_estimator("internal").internal);
  CHECK_THROWS_AS(app::load_estimator("no_such_estimator"), InputError);
  test::TempDir d("est_cli");
  CHECK(sh(kExe + " run --estimator no_such_estimator --in " + d.path.string() + " --out " +
           (d.path / "o").string() + " 2> " + (d.path / "err").string()) == 2);
  CHECK(file_text(d.path / "err").find("no_such_estimator") != std::string::npos);
}

TEST_CASE("pose coverage counts camera times with a pose within one frame period") {
  const std::vector<TimeNs> cam = {0, 50, 100, 150, 200};
  std::vector<StampedPose> poses = {{100, Pose()}, {150, Pose()}, {210, Pose()}};
  const app::PoseCoverage c = app::pose_coverage(poses, cam);
  CHECK(c.coverage == doctest::Approx(3.0 / 5.0));  // 100, 150, 200 (10 from 210); not 0, 50
  CHECK(c.time_to_first_pose_s == doctest::Approx(1e-7));
  CHECK(app::pose_coverage({}, cam).coverage == 0.0);
}

TEST_CASE("vifault through estimators/vifault.json gives the internal path's metrics byte for byte") {
  const fs::path& seq = rendered_sequence();
  test::TempDir d("est_same");
  write(d.path / "plan.json", kPlan);
  const std::string common = " --in " + seq.string() + " --faults " + (d.path / "plan.json").string() +
                             " --eval --force";
  REQUIRE(sh(kExe + " run --init static" + common + " --out " + (d.path / "int").string() +
             " > /dev/null 2>&1") == 0);
  REQUIRE(sh(kExe + " run --estimator vifault" + common + " --out " + (d.path / "ext").string() +
             " > /dev/null 2>&1") == 0);
  CHECK(file_text(d.path / "int" / "estimate.tum") == file_text(d.path / "ext" / "estimate.tum"));
  CHECK(file_text(d.path / "int" / "errors.csv") == file_text(d.path / "ext" / "errors.csv"));
  CHECK(comparable_metrics(d.path / "int" / "metrics.json") ==
        comparable_metrics(d.path / "ext" / "metrics.json"));
  CHECK(file_text(d.path / "int" / "fault_events.csv") ==
        file_text(d.path / "ext" / "fault_events.csv"));
  const Json e = load_json_file(d.path / "ext" / "estimator.json");
  CHECK(e["status"] == "ok");
  // The rest of what it wrote is kept (our run's own timing, health, ...).
  CHECK(fs::exists(d.path / "ext" / "estimator_out" / "run" / "timing.json"));
  CHECK(e["outputs_skipped"].empty());
  CHECK(e["coverage"].get<double>() > 0.5);
  // The scores are not trivially equal: the plan moved the estimate.
  const Json m = load_json_file(d.path / "ext" / "metrics.json");
  CHECK(m["/ate/se3/translation_m/mean"_json_pointer].get<double>() > 0.0);
  // Nothing of the scratch space is left beside or inside the output.
  for (const auto& f : fs::directory_iterator(d.path))
    CHECK_MESSAGE(f.path().filename().string().find(".partial") == std::string::npos, f.path());
  CHECK_FALSE(fs::exists(d.path / "ext" / ".work"));
}

TEST_CASE("the faulted folder links unchanged images and leaves its source byte-identical") {
  const fs::path& seq = rendered_sequence();
  test::TempDir d("est_links");
  write(d.path / "plan.json", kPlan);
  const auto before = tree(seq);
  REQUIRE(sh(kExe + " inject --in " + seq.string() + " --faults " + (d.path / "plan.json").string() +
             " --out " + (d.path / "f").string() + " > /dev/null") == 0);
  std::size_t linked = 0, written = 0;
  for (const auto& e : fs::recursive_directory_iterator(d.path / "f" / "mav0" / "cam0" / "data")) {
    struct stat st {};
    REQUIRE(::stat(e.path().c_str(), &st) == 0);
    (st.st_nlink > 1 ? linked : written) += 1;
  }
  // 5 s at 20 Hz: 0.5 s of noise and 0.3 s of freeze rewrite about 16 cam0 images.
  CHECK(written >= 10);
  CHECK(written <= 20);
  CHECK(linked >= 80);
  // A fault never writes through a link: the source is as it was.
  CHECK(tree(seq) == before);
}

TEST_CASE("failing estimators: each run gets its status, the process group goes, nothing is left") {
  const fs::path& seq = rendered_sequence();
  test::TempDir d("est_fail");
  struct Case {
    std::string name, command, status;
    double timeout = 30, memory = 0;
  };
  const std::string pid_file = (d.path / "bg.pid").string();
  const std::vector<Case> cases = {
      {"crash", "echo starting; exit 3", "crashed"},
      {"segv", "kill -SEGV $$", "crashed"},
      // The background child must die with the group when the timeout strikes.
      {"hang", "sleep 300 & echo $! > " + pid_file + "; sleep 300", "timeout", 1.5},
      {"silent", "true", "no_output"},
      {"garbage", "printf '1403715273.0 0 0 0 0 0 0 1\\nnot a pose\\n' > est.tum", "bad_output"},
      // Past its address-space limit the allocation fails and the program dies.
      {"memory", "exec /usr/bin/python3 -c 'x = bytearray(2 << 30)'", "crashed", 30, 256},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    Json j = {{"name", c.name}, {"command", {"/bin/sh", "-c", c.command}},
              {"trajectory", "est.tum"}, {"format", "tum"}, {"timeout_s", c.timeout}};
    if (c.memory > 0) j["memory_mb"] = c.memory;
    write(d.path / (c.name + ".json"), j.dump());
    const int rc = sh(kExe + " run --estimator " + (d.path / (c.name + ".json")).string() +
                      " --in " + seq.string() + " --eval --out " + (d.path / c.name).string() +
                      " > " + (d.path / (c.name + ".log")).string() + " 2>&1");
    CHECK(rc == 3);  // complete, with a failed estimator
    const Json e = load_json_file(d.path / c.name / "estimator.json");
    CHECK(e["status"] == c.status);
    CHECK(e["poses"] == 0);
    CHECK(fs::exists(d.path / c.name / "metrics.json"));
    CHECK(load_json_file(d.path / c.name / "metrics.json")["estimator"]["status"] == c.status);
  }
  CHECK(load_json_file(d.path / "crash" / "estimator.json")["log_tail"] == "starting\n");
  CHECK(load_json_file(d.path / "segv" / "estimator.json")["signal"] == 11);
  CHECK(load_json_file(d.path / "garbage" / "estimator.json")["detail"].get<std::string>().find(
            "est.tum:2") != std::string::npos);
  std::string bg = file_text(pid_file);
  while (!bg.empty() && (bg.back() == '\n' || bg.back() == ' ')) bg.pop_back();
  REQUIRE_FALSE(bg.empty());
  // Gone with its group: no such process, or a zombie (killed; the reaper here may be slow).
  const std::string stat = file_text("/proc/" + bg + "/stat");
  const auto paren = stat.rfind(')');
  const bool alive = !stat.empty() && paren != std::string::npos && paren + 2 < stat.size() &&
                     stat[paren + 2] != 'Z';
  CHECK_MESSAGE(!alive, "background child " << bg << ": " << stat);
  for (const auto& f : fs::directory_iterator(d.path))
    CHECK_MESSAGE(f.path().filename().string().find(".partial") == std::string::npos, f.path());
}

TEST_CASE("a campaign over several estimators completes with a failing one and scores each "
          "against its own baseline") {
  const fs::path& seq = rendered_sequence();
  test::TempDir d("est_camp");
  write(d.path / "crash.json",
        R"({"name": "crash", "command": ["/bin/sh", "-c", "exit 3"], "trajectory": "est.tum", "format": "tum", "timeout_s": 30})");
  Json camp = Json::parse(R"({"name": "est_camp", "frontend": "images", "init": "static",
    "estimators": ["internal", "vifault", "crash.json"],
    "families": [{"family": "camera_noise", "runs": [{"label": "sigma 8",
      "faults": [{"id": "n", "type": "camera_noise", "start": {"time_s": 2}, "duration": {"time_s": 1}, "sigma": 8}]}]}]})");
  camp["sequence"] = {{"path", seq.string()}};
  write(d.path / "camp.json", camp.dump(2));
  REQUIRE(sh(kExe + " campaign " + (d.path / "camp.json").string() + " --out " +
             (d.path / "out").string() + " -j 2 > " + (d.path / "log").string() + " 2>&1") == 0);
  const Json res = load_json_file(d.path / "out" / "results.json");
  std::map<std::string, Json> by_id;
  for (const auto& r : res["runs"]) by_id[r["id"].get<std::string>()] = r;
  REQUIRE(by_id.size() == 6);
  for (const char* est : {"internal", "vifault"}) {
    const Json& b = by_id[std::string(est) + "/baseline"];
    const Json& r = by_id[std::string(est) + "/camera_noise/sigma 8"];
    CHECK(b["status"] == "ok");
    CHECK(b["ate_vs_baseline_m"].get<double>() < 1e-9);  // itself
    CHECK(r["ate_vs_baseline_m"].get<double>() > 1e-6);
    CHECK(r["pose_coverage"].get<double>() > 0.5);
    CHECK(r["estimator"] == est);
  }
  // Same filter, same faults, same numbers through both paths.
  CHECK(by_id["internal/camera_noise/sigma 8"]["ate_m"] == by_id["vifault/camera_noise/sigma 8"]["ate_m"]);
  CHECK(by_id["crash/baseline"]["status"] == "crashed");
  CHECK(by_id["crash/camera_noise/sigma 8"]["status"] == "crashed");
  CHECK(by_id["crash/camera_noise/sigma 8"]["ate_m"].is_null());
  CHECK(by_id["crash/camera_noise/sigma 8"]["pose_coverage"] == 0.0);
  const std::string csv = file_text(d.path / "out" / "results.csv");
  CHECK(csv.find(",estimator,status,pose_coverage,first_pose_s\n") != std::string::npos);
  CHECK(csv.find(",crash,crashed,0,\n") != std::string::npos);
  for (const auto& e : fs::recursive_directory_iterator(d.path / "out")) {
    const std::string n = e.path().filename().string();
    CHECK_MESSAGE(n.find(".partial") == std::string::npos, e.path());
    CHECK_MESSAGE(n != ".work", e.path());
  }
}

TEST_CASE("vifault export kalibr round-trips through our own reader") {
  const Sequence seq = read_euroc(rendered_sequence());
  test::TempDir d("kalibr");
  REQUIRE(sh(kExe + " export kalibr --in " + rendered_sequence().string() + " --out " +
             (d.path / "k").string() + " > /dev/null") == 0);
  const Rig rig = read_kalibr_rig(d.path / "k");
  const CameraCalib* want[2] = {&seq.cam0.calib, &seq.cam1.calib};
  const CameraCalib* got[2] = {&rig.cam0, &rig.cam1};
  for (int c = 0; c < 2; ++c) {
    CAPTURE(c);
    CHECK(got[c]->model.width() == want[c]->model.width());
    CHECK(got[c]->model.height() == want[c]->model.height());
    CHECK(got[c]->model.model() == want[c]->model.model());
    CHECK(got[c]->model.intrinsics() == want[c]->model.intrinsics());  // shortest round-trip text
    CHECK(got[c]->model.distortion() == want[c]->model.distortion());
    CHECK((got[c]->T_B_C.matrix() - want[c]->T_B_C.matrix()).norm() < 1e-12);
  }
  CHECK(rig.imu.noise.gyro_noise_density == seq.imu_calib.noise.gyro_noise_density);
  CHECK(rig.imu.noise.accel_random_walk == seq.imu_calib.noise.accel_random_walk);
  CHECK(rig.imu.rate_hz == seq.imu_calib.rate_hz);
  // T_cn_cnm1 of cam1 is the stereo extrinsic cam0 -> cam1.
  const std::string cams = file_text(d.path / "k" / "camchain-imucam.yaml");
  CHECK(cams.find("T_cn_cnm1") != std::string::npos);
  // A broken file is an error naming it and the key.
  write(d.path / "k" / "imu.yaml", "imu0:\n  update_rate: 200\n");
  try {
    read_kalibr_rig(d.path / "k");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("imu.yaml") != std::string::npos);
    CHECK(std::string(e.what()).find("accelerometer_noise_density") != std::string::npos);
  }
}

TEST_CASE("vifault export kalibr of a sequence of each shipped rig gives the rig back") {
  for (const char* name : {"euroc", "xr_headset", "tumvi"}) {
    CAPTURE(name);
    const fs::path rig_dir = fs::path(VIFAULT_RIGS_DIR) / name;
    test::TempDir d(std::string("kalibr_") + name);
    REQUIRE(sh(kExe + " simulate --rig " + rig_dir.string() + " --duration 1 --no-images --out " +
               (d.path / "seq").string() + " > /dev/null 2>&1") == 0);
    REQUIRE(sh(kExe + " export kalibr --in " + (d.path / "seq").string() + " --out " +
               (d.path / "k").string() + " > /dev/null") == 0);
    const Rig want = read_kalibr_rig(rig_dir), got = read_kalibr_rig(d.path / "k");
    const CameraCalib* w[2] = {&want.cam0, &want.cam1};
    const CameraCalib* g[2] = {&got.cam0, &got.cam1};
    for (int c = 0; c < 2; ++c) {
      CAPTURE(c);
      CHECK(g[c]->model.width() == w[c]->model.width());
      CHECK(g[c]->model.height() == w[c]->model.height());
      CHECK(g[c]->model.model() == w[c]->model.model());
      CHECK((g[c]->model.intrinsics() - w[c]->model.intrinsics()).norm() < 1e-12);
      CHECK((g[c]->model.distortion() - w[c]->model.distortion()).norm() < 1e-12);
      CHECK((g[c]->T_B_C.matrix() - w[c]->T_B_C.matrix()).norm() < 1e-12);
    }
    CHECK(got.imu.rate_hz == want.imu.rate_hz);
    CHECK(std::abs(got.imu.noise.gyro_noise_density - want.imu.noise.gyro_noise_density) < 1e-12);
    CHECK(std::abs(got.imu.noise.accel_noise_density - want.imu.noise.accel_noise_density) < 1e-12);
    CHECK(std::abs(got.imu.noise.gyro_random_walk - want.imu.noise.gyro_random_walk) < 1e-12);
    CHECK(std::abs(got.imu.noise.accel_random_walk - want.imu.noise.accel_random_walk) < 1e-12);
  }
}

TEST_CASE("our filter without a start (no rest) completes its run with status no_output") {
  test::TempDir d("est_noinit");
  // A gyro bias ramp from the first sample: the IMU never looks at rest, and a static start
  // waits for rest (docs/vio.md).
  REQUIRE(sh(kExe + " simulate --duration 6 --no-images --out " + (d.path / "seq").string() +
             " > /dev/null 2>&1") == 0);
  write(d.path / "drift.json", R"({"seed": 1, "faults": [{"id": "d", "type": "imu_bias_drift",
      "start": {"sample": 0}, "duration": "end", "gyro_rate": 0.1}]})");
  const std::string args = " --in " + (d.path / "seq").string() + " --eval --init static";
  CHECK(sh(kExe + " run" + args + " --faults " + (d.path / "drift.json").string() + " --out " +
           (d.path / "o").string() + " > /dev/null 2>&1") == 3);
  const Json m = load_json_file(d.path / "o" / "metrics.json");
  CHECK(m["estimator"]["status"] == "no_output");
  CHECK(fs::exists(d.path / "o" / "health.csv"));
  // Control: the same sequence without the fault starts and is scored.
  CHECK(sh(kExe + " run" + args + " --out " + (d.path / "ok").string() + " > /dev/null 2>&1") == 0);
  CHECK(load_json_file(d.path / "ok" / "metrics.json").contains("ate"));
}
