// The user's own rig end to end: `vifault simulate --rig rigs/xr_headset` (a canted
// equidistant stereo pair, 1 kHz IMU) and `--rig rigs/tumvi` (TUM-VI's 195-degree lenses)
// rendered over the 20 s walk, then `vifault run --eval` with its defaults (image frontend,
// init auto), scored against the exact truth.
#include <doctest/doctest.h>

#include <algorithm>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const std::string kExe = VIFAULT_EXE;
const fs::path kRigs = VIFAULT_RIGS_DIR;

// The target for every shipped rig: ATE at most 1 cm, first pose within 1 s.
constexpr double kAteBound_m = 0.01;
constexpr double kFirstPoseBound_s = 1.0;

double ate_rmse(const Json& m) {
  return m.at(Json::json_pointer("/ate/se3/translation_m/rmse")).get<double>();
}

/// A copy of the sequence at `to` with edit() applied to the text of both cameras' sensor.yaml.
fs::path control_copy(const fs::path& seq, const fs::path& to,
                      const std::function<void(std::string&)>& edit) {
  REQUIRE(test::shell_status("cp -r " + seq.string() + " " + to.string()) == 0);
  for (const char* c : {"cam0", "cam1"}) {
    const fs::path y = to / "mav0" / c / "sensor.yaml";
    std::string text = read_text_file(y);
    edit(text);
    write_text_file(y, text);
  }
  return to;
}

/// Kinds of the detection intervals a run opened (detections.csv's onsets).
std::vector<std::string> detected_kinds(const fs::path& run) {
  std::vector<std::string> kinds;
  std::istringstream in(read_text_file(run / "detections.csv"));
  std::string line;
  while (std::getline(in, line)) {
    // t_ns,stream,event,kind,confidence
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    if (f.size() >= 4 && f[2] == "onset") kinds.push_back(f[3]);
  }
  return kinds;
}

/// The rig's rendered 20 s walk through `vifault run --eval`: ATE below 1 cm, first pose within
/// 1 s, no loss, no fault detected; the control, the same images with the lens described as
/// radial-tangential (the same coefficients), must exceed the ATE bound. With `desync_control`,
/// a right camera one frame late from 8 s must be detected as camera_desync (the detector that
/// stays quiet on the clean run is alive on this rig).
void check_rendered_rig(const std::string& rig, bool desync_control = false) {
  test::TempDir d("rig_rendered_" + rig);
  const fs::path seq = d.path / "seq", run = d.path / "run";
  REQUIRE(test::shell_status(kExe + " simulate --rig " + (kRigs / rig).string() +
                             " --duration 20 --out " + seq.string() + " > " +
                             (d.path / "sim.log").string() + " 2>&1") == 0);
  REQUIRE(test::shell_status(kExe + " run --in " + seq.string() + " --eval --out " +
                             run.string() + " > " + (d.path / "run.log").string() + " 2>&1") == 0);
  const Json m = load_json_file(run / "metrics.json");
  const double ate = ate_rmse(m);
  const double first = m["initialization"]["time_to_first_pose_s"].get<double>();
  MESSAGE(rig << ": ATE se3 RMSE " << ate * 1e3 << " mm, first pose at " << first << " s ("
              << m["initialization"]["started"] << ")");
  CHECK(ate < kAteBound_m);
  CHECK(first <= kFirstPoseBound_s);
  CHECK(m["initialization"]["losses"] == 0);
  const auto false_alarms = detected_kinds(run);
  MESSAGE(rig << ": " << false_alarms.size() << " detection intervals on the fault-free run");
  CHECK(false_alarms.empty());
  if (desync_control) {
    write_text_file(d.path / "desync.json",
                    R"({"seed": 1, "faults": [{"id": "late", "type": "camera_desync",
                        "start": {"time_s": 8}, "duration": {"time_s": 5}, "lag_frames": 1,
                        "streams": ["cam1"]}]})");
    REQUIRE(test::shell_status(kExe + " run --in " + seq.string() + " --faults " +
                               (d.path / "desync.json").string() + " --out " +
                               (d.path / "desync").string() + " > " +
                               (d.path / "desync.log").string() + " 2>&1") == 0);
    const auto kinds = detected_kinds(d.path / "desync");
    CHECK(std::count(kinds.begin(), kinds.end(), "camera_desync") > 0);
  }
  const fs::path ctl = control_copy(seq, d.path / "ctl", [](std::string& text) {
    const std::string from = "distortion_model: equidistant";
    const auto at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), "distortion_model: radial-tangential");
  });
  const int rc = test::shell_status(kExe + " run --in " + ctl.string() + " --eval --out " +
                                    (d.path / "ctl_run").string() + " > " +
                                    (d.path / "ctl.log").string() + " 2>&1");
  REQUIRE(rc == 0);
  const double ate_ctl = ate_rmse(load_json_file(d.path / "ctl_run" / "metrics.json"));
  MESSAGE(rig << ", the lens taken for radial-tangential: ATE se3 RMSE " << ate_ctl * 1e3 << " mm");
  CHECK(ate_ctl > kAteBound_m);
}

}  // namespace

// Measured: xr_headset 5.7 mm, first pose 0.8 s, no detection (control 0.92 m; a one-frame
// desync detected); tumvi 6.0 mm, 0.8 s, no detection (control 1.25 m).
TEST_CASE("slow: the shipped fisheye rigs rendered 20 s through vifault run: ATE below 1 cm, "
          "first pose within 1 s, no fault detected; the lens taken for a pinhole fails it") {
  SUBCASE("xr_headset (canted, 1 kHz IMU)") { check_rendered_rig("xr_headset", true); }
  SUBCASE("tumvi (about 195 degrees: a cube-map render)") { check_rendered_rig("tumvi"); }
}

TEST_CASE("a 30 Hz camera between the samples of a 1 kHz IMU: simulated tracks within 5 mm ATE; "
          "the filter told 0.6 px noise fails it") {
  // Measured over seeds 1-3: 3.6-3.7 mm (25 Hz, on IMU times: 4.6-5.7 mm); told 0.6 px: 45 mm.
  test::TempDir d("rig_rates");
  const fs::path seq = d.path / "seq";
  write_text_file(d.path / "c30.json", R"({"camera": {"rate_hz": 30}})");
  REQUIRE(test::shell_status(kExe + " simulate --config " + (d.path / "c30.json").string() +
                             " --rig " + (kRigs / "xr_headset").string() +
                             " --duration 20 --no-images --out " + seq.string() + " > " +
                             (d.path / "sim.log").string() + " 2>&1") == 0);
  const auto run = [&](const std::string& name, const std::string& extra) {
    const fs::path out = d.path / name;
    REQUIRE(test::shell_status(kExe + " run --in " + seq.string() +
                               " --frontend simulated --seed 1 --eval --out " + out.string() +
                               extra + " > " + (d.path / (name + ".log")).string() + " 2>&1") == 0);
    return load_json_file(out / "metrics.json");
  };
  const Json m = run("run", "");
  const double ate = ate_rmse(m);
  MESSAGE("30 Hz / 1 kHz on tracks: ATE se3 RMSE " << ate * 1e3 << " mm");
  CHECK(ate < 0.005);
  CHECK(m["initialization"]["time_to_first_pose_s"].get<double>() <= kFirstPoseBound_s);
  CHECK(load_json_file(d.path / "run" / "config.json")["vio"]["msckf"]["max_clones"] == 20);
  write_text_file(d.path / "s06.json", R"({"msckf": {"sigma_px": 0.6}})");
  const double ate_ctl = ate_rmse(run("ctl", " --vio " + (d.path / "s06.json").string()));
  MESSAGE("told 0.6 px: ATE se3 RMSE " << ate_ctl * 1e3 << " mm");
  CHECK(ate_ctl > 0.005);
}

TEST_CASE("slow: a rig's camera-IMU time shift: stamps on the camera clock, applied by vifault "
          "run; ignored, the run fails the bound") {
  // rigs/euroc with timeshift_cam_imu 20 ms (Kalibr: t_imu = t_cam + shift). Measured over 20 s:
  // applied 5.09 mm (as without a shift), ignored 142 mm with 10 losses.
  test::TempDir d("rig_timeshift");
  const fs::path rig = d.path / "rig";
  fs::create_directories(rig);
  for (const char* f : {"camchain-imucam.yaml", "imu.yaml"}) {
    std::string text = read_text_file(kRigs / "euroc" / f);
    const std::string zero = "timeshift_cam_imu: 0.0\n", shift = "timeshift_cam_imu: 0.02\n";
    for (auto at = text.find(zero); at != std::string::npos; at = text.find(zero, at)) {
      text.replace(at, zero.size(), shift);
    }
    write_text_file(rig / f, text);
  }
  const fs::path seq = d.path / "seq";
  REQUIRE(test::shell_status(kExe + " simulate --rig " + rig.string() + " --duration 20 --out " +
                             seq.string() + " > " + (d.path / "sim.log").string() + " 2>&1") == 0);
  // The first frame is exposed at the first IMU time; its stamp is 20 ms earlier.
  const std::string cams = read_text_file(seq / "mav0" / "cam0" / "data.csv");
  const std::string imu = read_text_file(seq / "mav0" / "imu0" / "data.csv");
  const auto first_field = [](const std::string& csv) {
    const auto line = csv.find('\n') + 1;
    return std::stoll(csv.substr(line, csv.find(',', line) - line));
  };
  CHECK(first_field(imu) - first_field(cams) == 20'000'000);
  CHECK(read_text_file(seq / "mav0" / "cam1" / "sensor.yaml").find("timeshift_cam_imu: 0.02") !=
        std::string::npos);
  const auto run = [&](const fs::path& in, const std::string& name) {
    REQUIRE(test::shell_status(kExe + " run --in " + in.string() + " --eval --out " +
                               (d.path / name).string() + " > " +
                               (d.path / (name + ".log")).string() + " 2>&1") == 0);
    return load_json_file(d.path / name / "metrics.json");
  };
  const Json m = run(seq, "run");
  MESSAGE("20 ms shift applied: ATE se3 RMSE " << ate_rmse(m) * 1e3 << " mm, "
                                               << m["initialization"]["losses"] << " losses");
  CHECK(ate_rmse(m) < kAteBound_m);
  CHECK(m["initialization"]["losses"] == 0);
  // Control: the shift removed from sensor.yaml, so the frames are taken 20 ms early.
  const fs::path ctl = control_copy(seq, d.path / "ctl", [](std::string& text) {
    const auto at = text.find("timeshift_cam_imu:");
    REQUIRE(at != std::string::npos);
    text.erase(at, text.find('\n', at) + 1 - at);
  });
  const Json c = run(ctl, "ctl_run");
  MESSAGE("the shift ignored: ATE se3 RMSE " << ate_rmse(c) * 1e3 << " mm, "
                                             << c["initialization"]["losses"] << " losses");
  CHECK(ate_rmse(c) > kAteBound_m);
}
