// Hardening: every external input of the vifault binary, malformed on purpose. Each case runs
// the real binary and checks the contract of docs/inputs.md: exit status 2 (bad input), one
// `vifault: error:` line naming the file, line or key, and no output folder afterwards.
#include <doctest/doctest.h>

#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hardening_util.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

/// Field `k` (0-based, comma separated) of line `n` replaced by `value`.
void replace_field(const fs::path& f, int n, int k, const std::string& value) {
  std::string line = line_of(f, n);
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto p = line.find(',', start);
    fields.push_back(line.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  REQUIRE(k < static_cast<int>(fields.size()));
  fields[static_cast<std::size_t>(k)] = value;
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) out += (i ? "," : "") + fields[i];
  replace_line(f, n, out);
}

std::string run_args(const fs::path& seq, const std::string& extra = "") {
  return "run --in " + q(seq.string()) + " --out @OUT@" +
         " --frontend simulated --init truth " + extra;
}

const char* kPlanOk =
    R"({"seed": 1, "faults": [{"id": "d", "type": "camera_drop", "start": {"time_s": 0.5}, "duration": {"frames": 2}}]})";

}  // namespace

TEST_CASE("hardening: EuRoC CSV files (IMU, camera, ground truth)") {
  test::TempDir d("hard_csv");
  Batch b(d.path);
  int k = 0;
  // Each case: a fresh copy, one edit, `vifault run` must refuse it naming file:line.
  auto csv_case = [&](const std::string& what, const std::string& rel, auto&& edit,
                      std::vector<std::string> expect) {
    const fs::path seq = copy_sequence(d.path, "s" + std::to_string(k++));
    edit(seq / rel);
    for (auto& e : expect)
      if (e.rfind("FILE", 0) == 0) e = (seq / rel).string() + e.substr(4);
    b.expect_failure(what, run_args(seq), expect);
  };
  const std::string imu = "mav0/imu0/data.csv", cam = "mav0/cam0/data.csv",
                    cam1 = "mav0/cam1/data.csv", gt = "mav0/state_groundtruth_estimate0/data.csv";

  csv_case("IMU file missing", imu, [](const fs::path& f) { fs::remove(f); }, {"FILE", "cannot open"});
  csv_case("IMU file empty", imu, [](const fs::path& f) { write_text_file(f, ""); }, {"FILE", "no IMU samples"});
  csv_case("IMU header only", imu, [](const fs::path& f) { write_text_file(f, line_of(f, 1) + "\n"); },
           {"FILE", "no IMU samples"});
  csv_case("IMU truncated row", imu,
           [](const fs::path& f) { replace_line(f, 10, line_of(f, 10).substr(0, 30)); },
           {"FILE:10", "expected 7 fields"});
  csv_case("IMU truncated last row (no newline)", imu,
           [](const fs::path& f) {
             std::string s = read_text_file(f);
             write_text_file(f, s.substr(0, s.size() - 40));
           },
           {"FILE:", "expected 7 fields"});
  csv_case("IMU non-numeric field", imu, [](const fs::path& f) { replace_field(f, 10, 2, "abc"); },
           {"FILE:10", "'abc' is not a number"});
  csv_case("IMU NaN", imu, [](const fs::path& f) { replace_field(f, 10, 4, "nan"); },
           {"FILE:10", "not a finite number"});
  csv_case("IMU Inf", imu, [](const fs::path& f) { replace_field(f, 10, 5, "-inf"); },
           {"FILE:10", "not a finite number"});
  csv_case("IMU overflowing number", imu, [](const fs::path& f) { replace_field(f, 10, 6, "1e999"); },
           {"FILE:10", "is not a number"});
  csv_case("IMU fractional timestamp", imu, [](const fs::path& f) { replace_field(f, 10, 0, "12.5"); },
           {"FILE:10", "not an integer"});
  csv_case("IMU duplicate timestamp", imu, [](const fs::path& f) { replace_line(f, 10, line_of(f, 9)); },
           {"FILE:10", "not after the previous"});
  csv_case("IMU non-monotonic timestamp", imu, [](const fs::path& f) { replace_line(f, 10, line_of(f, 5)); },
           {"FILE:10", "must increase strictly"});
  csv_case("camera file missing", cam, [](const fs::path& f) { fs::remove(f); }, {"FILE", "cannot open"});
  csv_case("camera file empty", cam, [](const fs::path& f) { write_text_file(f, ""); }, {"FILE", "no camera frames"});
  csv_case("camera (right) file empty", cam1, [](const fs::path& f) { write_text_file(f, "#timestamp [ns],filename\n"); },
           {"FILE", "no camera frames"});
  csv_case("camera row with 3 fields", cam, [](const fs::path& f) { replace_line(f, 5, line_of(f, 5) + ",x"); },
           {"FILE:5", "expected 2 fields"});
  csv_case("camera non-numeric timestamp", cam, [](const fs::path& f) { replace_field(f, 5, 0, "t5"); },
           {"FILE:5", "not an integer"});
  csv_case("camera duplicate timestamp", cam, [](const fs::path& f) { replace_line(f, 5, line_of(f, 4)); },
           {"FILE:5", "not after the previous"});
  csv_case("ground truth truncated row", gt, [](const fs::path& f) { replace_line(f, 20, line_of(f, 20).substr(0, 50)); },
           {"FILE:20", "expected 17 fields"});
  csv_case("ground truth NaN", gt, [](const fs::path& f) { replace_field(f, 20, 2, "NaN"); },
           {"FILE:20", "NaN"});
  csv_case("ground truth non-unit quaternion", gt, [](const fs::path& f) { replace_field(f, 20, 4, "3"); },
           {"FILE:20", "unit norm"});
  csv_case("ground truth non-monotonic", gt, [](const fs::path& f) { replace_line(f, 20, line_of(f, 3)); },
           {"FILE:20", "must increase strictly"});
  csv_case("ground truth non-numeric", gt, [](const fs::path& f) { replace_field(f, 20, 9, "fast"); },
           {"FILE:20", "'fast' is not a number"});

  // The same reader behind `vifault inject`.
  const fs::path seq = copy_sequence(d.path, "inj");
  replace_field(seq / imu, 30, 1, "1,2");
  write_text_file(d.path / "plan.json", kPlanOk);
  b.expect_failure("IMU extra field (inject)",
                 "inject --in " + q(seq.string()) + " --faults " + q((d.path / "plan.json").string()) +
                     " --out @OUT@",
                 {(seq / imu).string() + ":30", "expected 7 fields"});
  // Not a sequence at all.
  b.expect_failure("--in missing", run_args(d.path / "nothere"), {"nothere", "not a EuRoC ASL folder"});
  fs::create_directories(d.path / "empty_dir");
  b.expect_failure("--in without mav0", run_args(d.path / "empty_dir"), {"empty_dir", "no mav0"});
}

TEST_CASE("hardening: sensor.yaml files and vifault.json") {
  test::TempDir d("hard_yaml");
  Batch b(d.path);
  int k = 0;
  auto yaml_case = [&](const std::string& what, const std::string& rel, auto&& edit,
                       std::vector<std::string> expect) {
    const fs::path seq = copy_sequence(d.path, "s" + std::to_string(k++));
    edit(seq / rel);
    for (auto& e : expect)
      if (e.rfind("FILE", 0) == 0) e = (seq / rel).string() + e.substr(4);
    b.expect_failure(what, run_args(seq), expect);
  };
  const std::string cam = "mav0/cam0/sensor.yaml", cam1 = "mav0/cam1/sensor.yaml",
                    imu = "mav0/imu0/sensor.yaml", meta = "vifault.json";
  auto sub = [](std::string from, std::string to) {
    return [from, to](const fs::path& f) { replace_text(f, from, to); };
  };
  auto set_line = [](std::string key, std::string text) {
    return [key, text](const fs::path& f) {
      edit_file(f, [&](std::string& s) {
        const auto p = s.find("\n" + key + ":");
        REQUIRE(p != std::string::npos);
        const auto e = s.find('\n', p + 1);
        s.replace(p + 1, e - p - 1, text);
      });
    };
  };
  yaml_case("camera yaml missing", cam, [](const fs::path& f) { fs::remove(f); }, {"FILE", "not found"});
  yaml_case("camera yaml empty", cam, [](const fs::path& f) { write_text_file(f, ""); }, {"FILE", "expected a YAML mapping"});
  yaml_case("camera yaml plain text", cam, [](const fs::path& f) { write_text_file(f, "hello\n"); },
            {"FILE", "expected a YAML mapping"});
  yaml_case("camera yaml syntax error", cam, [](const fs::path& f) { write_text_file(f, "rate_hz: [1, 2\n"); },
            {"FILE:", "invalid YAML"});
  yaml_case("camera T_BS non-numeric", cam, sub("data: [", "data: [abc"), {"FILE:", "wrong type"});
  yaml_case("camera T_BS 15 numbers", cam, sub("data: [", "data: [1, "), {"FILE", "T_BS.data", "16 numbers"});
  yaml_case("camera T_BS not rigid", cam, sub("data: [", "data: [7"), {"FILE", "T_BS", "rigid"});
  yaml_case("camera T_BS missing", cam, sub("T_BS:", "T_XX:"), {"FILE", "'T_BS' missing"});
  yaml_case("camera rate_hz negative", cam, set_line("rate_hz", "rate_hz: -20"), {"FILE", "rate_hz", "positive"});
  yaml_case("camera rate_hz Inf", cam, set_line("rate_hz", "rate_hz: .inf"), {"FILE", "rate_hz", "finite"});
  yaml_case("camera rate_hz string", cam, set_line("rate_hz", "rate_hz: fast"), {"FILE", "rate_hz", "wrong type"});
  yaml_case("camera rate_hz missing", cam, set_line("rate_hz", "rate: 20"), {"FILE", "'rate_hz' missing"});
  yaml_case("camera resolution zero", cam, set_line("resolution", "resolution: [0, 480]"),
            {"FILE", "resolution", "positive"});
  yaml_case("camera resolution 3 values", cam, set_line("resolution", "resolution: [752, 480, 1]"),
            {"FILE", "resolution", "[width, height]"});
  yaml_case("camera intrinsics NaN", cam, set_line("intrinsics", "intrinsics: [.nan, 457, 367, 248]"),
            {"FILE", "intrinsics", "finite"});
  yaml_case("camera intrinsics negative focal", cam, set_line("intrinsics", "intrinsics: [-458, 457, 367, 248]"),
            {"FILE", "intrinsics", "positive"});
  yaml_case("camera intrinsics 3 values", cam, set_line("intrinsics", "intrinsics: [458, 457, 367]"),
            {"FILE", "intrinsics", "fu, fv, cu, cv"});
  yaml_case("camera model unsupported", cam, set_line("camera_model", "camera_model: omni"),
            {"FILE", "camera_model", "pinhole"});
  yaml_case("camera distortion model unknown", cam, set_line("distortion_model", "distortion_model: fisheye9"),
            {"FILE", "distortion_model"});
  yaml_case("camera distortion 3 values", cam,
            set_line("distortion_coefficients", "distortion_coefficients: [0.1, 0.2, 0.3]"),
            {"FILE", "distortion_coefficients", "4 numbers"});
  yaml_case("camera distortion Inf", cam,
            set_line("distortion_coefficients", "distortion_coefficients: [0.1, .inf, 0, 0]"),
            {"FILE", "distortion_coefficients", "finite"});
  yaml_case("camera comment is a list", cam, set_line("comment", "comment: [1, 2]"), {"FILE:", "wrong type"});
  yaml_case("right camera yaml plain text", cam1, [](const fs::path& f) { write_text_file(f, "- 1\n- 2\n"); },
            {"FILE", "expected a YAML mapping"});
  yaml_case("IMU yaml missing", imu, [](const fs::path& f) { fs::remove(f); }, {"FILE", "not found"});
  yaml_case("IMU yaml empty", imu, [](const fs::path& f) { write_text_file(f, ""); }, {"FILE", "expected a YAML mapping"});
  yaml_case("IMU noise density missing", imu, set_line("gyroscope_noise_density", "gyro_noise: 1"),
            {"FILE", "'gyroscope_noise_density' missing"});
  yaml_case("IMU noise density negative", imu, set_line("accelerometer_noise_density", "accelerometer_noise_density: -2e-3"),
            {"FILE", "positive and finite"});
  yaml_case("IMU random walk NaN", imu, set_line("gyroscope_random_walk", "gyroscope_random_walk: .nan"),
            {"FILE", "positive and finite"});
  yaml_case("IMU rate_hz string", imu, set_line("rate_hz", "rate_hz: [200]"), {"FILE", "rate_hz", "wrong type"});
  yaml_case("vifault.json empty", meta, [](const fs::path& f) { write_text_file(f, ""); }, {"FILE", "empty"});
  yaml_case("vifault.json syntax error", meta, [](const fs::path& f) { write_text_file(f, "{\"seed\": 1,\n"); },
            {"FILE:2:", "invalid JSON"});
  yaml_case("vifault.json not an object", meta, [](const fs::path& f) { write_text_file(f, "[1, 2]\n"); },
            {"FILE", "expected a JSON object"});
  yaml_case("vifault.json has_images wrong type", meta,
            [](const fs::path& f) { replace_text(f, "\"has_images\": false", "\"has_images\": \"no\""); },
            {"FILE", "has_images", "true or false"});
}

TEST_CASE("hardening: --vio config of vifault run") {
  test::TempDir d("hard_vio");
  Batch b(d.path);
  const fs::path seq = shared_sequence();
  int n_cfg = 0;
  auto vio_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path cfg = d.path / ("vio" + std::to_string(n_cfg++) + ".json");
    write_text_file(cfg, text);
    expect.push_back(cfg.string());
    b.expect_failure(what, run_args(seq, "--vio " + q(cfg.string())), expect);
  };
  vio_case("unknown top-level key", R"({"msckf": {}, "msckff": {}})", {"'msckff'", "unknown key"});
  vio_case("unknown nested key", R"({"msckf": {"max_clone": 10}})", {"msckf", "'max_clone'", "unknown key"});
  vio_case("wrong type", R"({"msckf": {"sigma_px": "one"}})", {"msckf", "'sigma_px'", "expected a number"});
  vio_case("out of range", R"({"msckf": {"max_clones": 1000}})", {"msckf", "'max_clones'", "out of range"});
  vio_case("invalid value", R"({"msckf": {"given_init_sigma_pos": -1}})",
           {"msckf", "given_init_sigma_pos must be > 0"});
  vio_case("not an object", R"([1])", {"top level", "expected a JSON object"});
  vio_case("syntax error", "{\"msckf\": {\n", {":2:", "invalid JSON"});
  vio_case("empty", "", {"empty"});
  b.expect_failure("--vio missing", run_args(seq, "--vio " + q((d.path / "nothere.json").string())),
                 {"nothere.json", "cannot open"});
}

TEST_CASE("hardening: vifault simulate config, trajectory file and flags") {
  test::TempDir d("hard_sim");
  Batch b(d.path);
  int n_cfg = 0;
  auto sim_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path cfg = d.path / ("sim" + std::to_string(n_cfg++) + ".json");
    write_text_file(cfg, text);
    expect.push_back(cfg.string());
    b.expect_failure(what, "simulate --no-images --config " + q(cfg.string()) + " --out @OUT@",
                   expect);
  };
  sim_case("unknown key", R"({"duration_s": 2, "durration_s": 3})", {"'durration_s'", "unknown key"});
  sim_case("wrong type", R"({"duration_s": "two"})", {"'duration_s'", "expected a number"});
  sim_case("out of range", R"({"duration_s": -1})", {"'duration_s'", "out of range"});
  sim_case("seed negative", R"({"duration_s": 2, "seed": -4})", {"'seed'", "non-negative integer"});
  sim_case("unknown trajectory type", R"({"duration_s": 2, "trajectory": {"type": "zigzag"}})",
           {"'trajectory.type'", "xr_walk"});
  sim_case("trajectory not an object", R"({"duration_s": 2, "trajectory": 5})", {"'trajectory'", "object"});
  sim_case("syntax error", "{\"duration_s\": 2,,}", {":1:", "invalid JSON"});
  sim_case("number overflowing a double", R"({"duration_s": -1e999})", {"invalid JSON", "1e999"});
  sim_case("empty", "  \n", {"empty"});
  b.expect_failure("--config missing", "simulate --config " + q((d.path / "no.json").string()) + " --out @OUT@",
                 {"no.json", "cannot open"});
  b.expect_failure("--duration negative", "simulate --no-images --duration -1 --out @OUT@",
                 {"--duration", "out of range"});
  b.expect_failure("--duration NaN", "simulate --no-images --duration nan --out @OUT@",
                 {"duration"});
  // Trajectory files to replay (TUM).
  int n_tum = 0;
  auto traj_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path tum = d.path / ("traj" + std::to_string(n_tum++) + ".tum");
    write_text_file(tum, text);
    expect.push_back(tum.string());
    b.expect_failure(what, "simulate --no-images --duration 1 --trajectory " + q(tum.string()) + " --out @OUT@",
                   expect);
  };
  traj_case("TUM non-numeric", "0 0 0 1 0 0 0 1\n1 0 zero 1 0 0 0 1\n", {":2", "'zero' is not a number"});
  traj_case("TUM duplicate timestamps", "0 0 0 1 0 0 0 1\n0 0 0 1 0 0 0 1\n", {":2", "not after the previous"});
  traj_case("TUM truncated row", "0 0 0 1 0 0 0 1\n1 0 0 1 0\n", {":2", "expected 8 fields"});
  b.expect_failure("--trajectory missing", "simulate --no-images --trajectory " + q((d.path / "gone.tum").string()) +
                     " --out @OUT@",
                 {"gone.tum"});
}

TEST_CASE("hardening: fault plans (vifault inject)") {
  test::TempDir d("hard_plan");
  Batch b(d.path);
  const fs::path seq = shared_sequence();
  int n_plan = 0;
  auto plan_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path plan = d.path / ("plan" + std::to_string(n_plan++) + ".json");
    write_text_file(plan, text);
    expect.push_back(plan.string());
    b.expect_failure(what, "inject --in " + q(seq.string()) + " --faults " + q(plan.string()) + " --out @OUT@",
                   expect);
  };
  auto one = [](const std::string& body) { return R"({"seed": 1, "faults": [{"id": "f", )" + body + "}]}"; };
  plan_case("unknown top-level key", R"({"seed": 1, "faults": [], "fautls": []})", {"'fautls'", "unknown key"});
  plan_case("unknown fault key", one(R"("type": "imu_noise", "factor": 2, "factr": 3, "start": {"time_s": 1}, "duration": "end")"),
            {"factr", "unknown key"});
  plan_case("unknown fault type", one(R"("type": "camera_drp", "start": {"frame": 1}, "duration": "end")"),
            {"camera_drp", "camera_drop"});
  plan_case("wrong type", one(R"("type": "imu_noise", "factor": "x", "start": {"time_s": 1}, "duration": "end")"),
            {"factor", "expected a number"});
  plan_case("out of range severity", one(R"("type": "imu_noise", "factor": 0.5, "start": {"time_s": 1}, "duration": "end")"),
            {"factor", ">= 1"});
  plan_case("probability above 1", one(R"("type": "camera_random_drop", "probability": 1.5, "start": {"frame": 1}, "duration": "end")"),
            {"probability"});
  plan_case("negative start", one(R"("type": "camera_drop", "start": {"time_s": -1}, "duration": "end")"),
            {"start.time_s", ">= 0"});
  plan_case("window starts after the sequence", one(R"("type": "camera_drop", "start": {"time_s": 10}, "duration": {"frames": 2})"),
            {"start.time_s", "outside the sequence"});
  plan_case("window ends after the sequence", one(R"("type": "camera_drop", "start": {"frame": 50}, "duration": {"frames": 200})"),
            {"duration.frames", "after the last frame"});
  plan_case("window time ends after the sequence", one(R"("type": "imu_dropout", "start": {"time_s": 2}, "duration": {"time_s": 5})"),
            {"duration.time_s", "after the last"});
  plan_case("start frame outside", one(R"("type": "camera_drop", "start": {"frame": 61}, "duration": "end")"),
            {"start.frame", "outside the sequence"});
  plan_case("huge start time", one(R"("type": "camera_drop", "start": {"time_s": 1e308}, "duration": {"time_s": 1e308})"),
            {"start.time_s", "outside the sequence"});
  plan_case("huge sample count", one(R"("type": "imu_dropout", "start": {"sample": 50}, "duration": {"samples": 9223372036854775807})"),
            {"duration.samples", "after the last sample"});
  plan_case("frame index for an IMU fault", one(R"("type": "imu_dropout", "start": {"frame": 5}, "duration": "end")"),
            {"start.frame", "IMU fault"});
  plan_case("duplicate id", R"({"seed": 1, "faults": [{"id": "a", "type": "camera_drop", "start": {"frame": 1}, "duration": "end"},
      {"id": "a", "type": "camera_drop", "start": {"frame": 2}, "duration": "end"}]})", {"duplicate"});
  plan_case("number overflowing a double", one(R"("type": "imu_noise", "factor": 1e400, "start": {"time_s": 1}, "duration": "end")"),
            {"invalid JSON", "1e400"});
  plan_case("top level array", "[]", {"top level", "expected a JSON object"});
  plan_case("syntax error", "{\"seed\": 1,\n \"faults\": [}\n", {":2:", "invalid JSON"});
  plan_case("empty", "", {"empty"});
  b.expect_failure("--faults missing", "inject --in " + q(seq.string()) + " --faults " + q((d.path / "none.json").string()) +
                     " --out @OUT@",
                 {"none.json", "cannot open"});
}

TEST_CASE("hardening: vifault eval inputs (TUM, EuRoC ground truth, options, fault log)") {
  test::TempDir d("hard_eval");
  Batch b(d.path);
  const fs::path gt = shared_sequence() / "mav0/state_groundtruth_estimate0/data.csv";
  int n_est = 0;
  auto tum_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path est = d.path / ("est" + std::to_string(n_est++) + ".tum");
    write_text_file(est, text);
    expect.push_back(est.string());
    b.expect_failure(what, "eval --est " + q(est.string()) + " --ref " + q(gt.string()) + " --out @OUT@",
                   expect);
  };
  const std::string t0 = "1403715273.0 0 0 1 0 0 0 1\n";
  tum_case("TUM empty", "", {"no poses"});
  tum_case("TUM comments only", "# timestamp tx ty tz qx qy qz qw\n", {"no poses"});
  tum_case("TUM truncated row", t0 + "1403715273.5 0 0\n", {":2", "expected 8 fields"});
  tum_case("TUM non-numeric", t0 + "1403715273.5 0 0 one 0 0 0 1\n", {":2", "'one' is not a number"});
  tum_case("TUM bad timestamp", t0 + "14037x5273.5 0 0 1 0 0 0 1\n", {":2", "not a time in seconds"});
  tum_case("TUM NaN timestamp", t0 + "nan 0 0 1 0 0 0 1\n", {":2", "not a time in seconds"});
  tum_case("TUM duplicate timestamps", t0 + t0, {":2", "not after the previous"});
  tum_case("TUM non-monotonic", t0 + "1403715272.5 0 0 1 0 0 0 1\n", {":2", "must increase strictly"});
  tum_case("TUM timestamp beyond int64 ns", "9999999999.5 0 0 1 0 0 0 1\n", {":1", "not a time in seconds"});
  tum_case("TUM timestamp 1e300", "1e300 0 0 1 0 0 0 1\n", {":1", "not a time in seconds"});
  tum_case("TUM non-unit quaternion", t0 + "1403715273.5 0 0 1 0 0 0 2\n", {":2", "unit norm"});
  b.expect_failure("--est missing", "eval --est " + q((d.path / "no.tum").string()) + " --ref " + q(gt.string()) +
                     " --out @OUT@",
                 {"no.tum", "cannot open"});
  b.expect_failure("--ref missing", "eval --est " + q(gt.string()) + " --ref " + q((d.path / "noref.csv").string()) +
                     " --out @OUT@",
                 {"noref.csv", "cannot open"});
  int n_cfg = 0;
  auto cfg_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path cfg = d.path / ("eval" + std::to_string(n_cfg++) + ".json");
    write_text_file(cfg, text);
    expect.push_back(cfg.string());
    b.expect_failure(what, "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --config " + q(cfg.string()) +
                             " --out @OUT@",
                   expect);
  };
  cfg_case("options unknown key", R"({"maxdt": 1})", {"'maxdt'", "unknown key"});
  cfg_case("options wrong type", R"({"max_dt_s": "small"})", {"'max_dt_s'", "expected a number"});
  cfg_case("options out of range", R"({"max_dt_s": -1})", {"max_dt_s", ">= 0"});
  cfg_case("options bad RPE delta", R"({"rpe_deltas": ["1x"]})", {"rpe_deltas", "1x"});
  cfg_case("options bad align", R"({"align": ["affine"]})", {"affine"});
  cfg_case("options number overflowing a double", R"({"max_dt_s": 1e400})", {"invalid JSON", "1e400"});
  int n_log = 0;
  auto log_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path log = d.path / ("events" + std::to_string(n_log++) + ".csv");
    write_text_file(log, text);
    expect.push_back(log.string());
    b.expect_failure(what, "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --faults " + q(log.string()) +
                             " --out @OUT@",
                   expect);
  };
  log_case("fault log missing column", "t_ns,type\n1,camera_drop\n", {"fault_id"});
  log_case("fault log bad number", "t_ns,fault_id\n1403715273000000000,a\nsoon,a\n", {":3", "not an integer"});
  log_case("fault log short row", "t_ns,fault_id,type\n1403715273000000000\n", {":2"});
  b.expect_failure("--rpe-delta bad", "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) +
                     " --rpe-delta 5q --out @OUT@",
                 {"5q"});
  b.expect_failure("--align-window bad", "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) +
                     " --align-window 1:abc --out @OUT@",
                 {"--align-window", "abc"});
}

TEST_CASE("hardening: campaign files") {
  // load_campaign's key-by-key validation is in tests/app/test_campaign.cpp; here the binary.
  test::TempDir d("hard_camp");
  Batch b(d.path);
  int n_c = 0;
  auto camp_case = [&](const std::string& what, const std::string& text, std::vector<std::string> expect) {
    const fs::path c = d.path / ("c" + std::to_string(n_c++) + ".json");
    write_text_file(c, text);
    expect.push_back(c.string());
    b.expect_failure(what, "campaign " + q(c.string()) + " --out @OUT@" + " --cache " +
                             q((d.path / "cache").string()),
                   expect);
  };
  const std::string fam = R"("families": [{"family": "a", "runs": [{"label": "r", "faults": []}]}])";
  camp_case("unknown key", R"({"name": "x", )" + fam + R"(, "seedz": [1]})", {"'seedz'", "unknown key"});
  camp_case("missing name", "{" + fam + "}", {"'name'"});
  camp_case("wrong type", R"({"name": "x", "seeds": "one", )" + fam + "}", {"'seeds'"});
  camp_case("bad enum", R"({"name": "x", "frontend": "pixels", )" + fam + "}", {"'frontend'", "images"});
  camp_case("syntax error", "{\"name\": \"x\",\n\n", {":", "invalid JSON"});
  camp_case("empty", "", {"empty"});
  b.expect_failure("campaign file missing", "campaign " + q((d.path / "none.json").string()) + " --out @OUT@",
                 {"none.json", "cannot open"});
}

TEST_CASE("hardening: images of the wrong size or depth, unreadable and missing PNGs") {
  test::TempDir d("hard_img");
  Batch b(d.path);
  write_text_file(d.path / "plan.json", kPlanOk);
  // A 1 s sequence with real PNGs (8-bit grey, 752 x 480) and has_images true.
  const Result sim = run_vifault("simulate --no-images --duration 1 --out " + q((d.path / "base").string()), d.path);
  REQUIRE_MESSAGE(sim.rc == 0, sim.err);
  replace_text(d.path / "base/vifault.json", "\"has_images\": false", "\"has_images\": true");
  const cv::Mat grey(480, 752, CV_8UC1, cv::Scalar(90));
  for (const char* cam : {"cam0", "cam1"}) {
    const fs::path dir = d.path / "base/mav0" / cam;
    std::istringstream csv(read_text_file(dir / "data.csv"));
    std::string line;
    while (std::getline(csv, line)) {
      if (line.empty() || line[0] == '#') continue;
      REQUIRE(cv::imwrite((dir / "data" / line.substr(line.find(',') + 1)).string(), grey));
    }
  }
  auto inject = [&](const fs::path& seq, const std::string& out = "@OUT@") {
    return "inject --in " + q(seq.string()) + " --faults " + q((d.path / "plan.json").string()) + " --out " + out;
  };
  // The well-formed image sequence is accepted (so the failures below are the edits').
  {
    const Result ok = run_vifault(inject(d.path / "base", q((d.path / "ok").string())), d.path);
    CHECK_MESSAGE(ok.rc == 0, ok.err);
    CHECK(fs::exists(d.path / "ok/mav0/cam1/data"));
  }
  int k = 0;
  auto img_case = [&](const std::string& what, auto&& make, std::vector<std::string> expect) {
    const fs::path seq = d.path / ("s" + std::to_string(k++));
    fs::copy(d.path / "base", seq, fs::copy_options::recursive);
    const std::string name = line_of(seq / "mav0/cam1/data.csv", 8);
    const fs::path img = seq / "mav0/cam1/data" / name.substr(name.find(',') + 1);
    make(img);
    expect.push_back(img.string());
    b.expect_failure(what, inject(seq), expect);
  };
  img_case("image of the wrong size", [](const fs::path& p) { cv::imwrite(p.string(), cv::Mat(240, 376, CV_8UC1, cv::Scalar(1))); },
           {"376x240", "752x480"});
  img_case("image 16-bit", [](const fs::path& p) { cv::imwrite(p.string(), cv::Mat(480, 752, CV_16UC1, cv::Scalar(1000))); },
           {"8-bit single-channel"});
  img_case("image colour", [](const fs::path& p) { cv::imwrite(p.string(), cv::Mat(480, 752, CV_8UC3, cv::Scalar(1, 2, 3))); },
           {"8-bit single-channel"});
  img_case("PNG truncated", [](const fs::path& p) {
    const std::string s = read_text_file(p);
    write_text_file(p, s.substr(0, 60));
  }, {"unreadable"});
  img_case("PNG garbage bytes", [](const fs::path& p) { write_text_file(p, "\x89PNG\r\n\x1a\n this is not a png"); },
           {"unreadable"});
  img_case("PNG empty file", [](const fs::path& p) { write_text_file(p, ""); }, {"unreadable"});
  img_case("PNG missing", [](const fs::path& p) { fs::remove(p); }, {"missing"});
}

TEST_CASE("hardening: the command line itself (subcommands, options)") {
  test::TempDir d("hard_cli");
  const fs::path seq = shared_sequence();
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  {
    Batch b(d.path);
    b.expect_failure("unknown subcommand", "frobnicate",
                     {"unknown subcommand 'frobnicate'", "(see vifault --help)"});
    b.expect_failure("unknown subcommand with options", "frobnicate --out @OUT@ --force",
                     {"unknown subcommand 'frobnicate'"});
    b.expect_failure("no subcommand", "", {"no subcommand given", "simulate", "campaign"});
    b.expect_failure("unknown top-level option", "--frobnicate", {"unknown option '--frobnicate'"});
    b.expect_failure("unknown top-level option before a subcommand",
                     "--frobnicate simulate --no-images --duration 1 --out @OUT@",
                     {"unknown option '--frobnicate' (see vifault --help)"});
    b.expect_failure("unknown option of run", run_args(seq, "--frobnicate"),
                     {"run: unknown option '--frobnicate'", "(see vifault run --help)"});
    b.expect_failure("misspelt option of simulate",
                     "simulate --no-images --durration 1 --out @OUT@",
                     {"simulate: unknown option '--durration'"});
    b.expect_failure(
        "unknown short option of eval",
        "eval -x --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out @OUT@",
        {"eval: unknown option '-x'"});
    b.expect_failure(
        "unknown option of campaign merge",
        "campaign merge --out @OUT@ --frobnicate " + q((d.path / "shard").string()),
        {"campaign merge: unknown option '--frobnicate'", "vifault campaign merge --help"});
    b.expect_failure(
        "stray argument of eval",
        "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out @OUT@ stray",
        {"eval: unexpected argument 'stray'"});
    b.expect_failure("required option missing", "run --in " + q(seq.string()),
                     {"run: ", "--out", "required"});
    b.expect_failure("option value not a number", "simulate --no-images --duration abc --out @OUT@",
                     {"simulate: ", "--duration", "abc"});
    b.expect_failure("option without its value", "simulate --no-images --out",
                     {"simulate: ", "--out"});
  }
  // --help and --version are answers, not errors: stdout, exit 0.
  for (const char* args : {"--help", "--version", "run --help", "campaign merge --help"}) {
    ++case_count();
    const Result r = run_vifault(args, d.path);
    INFO("vifault " << args << "\n  stderr: " << r.err);
    CHECK(r.rc == 0);
    CHECK(r.err.empty());
    CHECK_FALSE(r.out.empty());
  }
}

TEST_CASE("hardening: outputs are never overwritten without --force, never half-written") {
  test::TempDir d("hard_out");
  const fs::path seq = shared_sequence();
  write_text_file(d.path / "plan.json", kPlanOk);
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  const std::vector<fs::path> roots{d.path, seq.parent_path()};
  struct Cmd {
    std::string name, args;
    fs::path out;
  };
  const fs::path o = d.path / "existing";
  const std::vector<Cmd> cmds = {
      {"simulate", "simulate --no-images --duration 1 --out " + q(o.string()), o},
      {"inject",
       "inject --in " + q(seq.string()) + " --faults " + q((d.path / "plan.json").string()) +
           " --out " + q(o.string()),
       o},
      {"run",
       "run --in " + q(seq.string()) + " --out " + q(o.string()) +
           " --frontend simulated --init truth",
       o},
      {"eval",
       "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out " + q(o.string()), o},
  };
  const RunEnv env{d.path, "", ""};
  test::TempDir capture("hard_out_capture");
  for (const auto& c : cmds) {
    ++case_count();
    fs::remove_all(o);
    fs::create_directories(o);
    write_text_file(o / "keep.txt", "mine");
    if (c.name == "eval") {
      fs::remove_all(o);
      write_text_file(o, "mine");
    }
    // Refused: not a byte changes anywhere.
    const Snapshot before = snapshot(roots);
    const Result r = run_vifault(c.args, capture.path, 60, c.name, env);
    const auto written = snapshot_diff(before, snapshot(roots));
    INFO(c.name << ": " << r.err);
    CHECK(r.rc == 2);
    CHECK(count_error_lines(r.err) == 1);
    CHECK(
        (r.err.find("exists") != std::string::npos && r.err.find("--force") != std::string::npos));
    CHECK(read_text_file(c.name == "eval" ? o : o / "keep.txt") == "mine");
    CHECK_MESSAGE(written.empty(), "written although refused:" << join_lines(written));
    // With --force it is replaced, and nothing else changes (no temporary file, no partial
    // folder left beside it).
    const Snapshot before_force = snapshot(roots);
    const Result f = run_vifault(c.args + " --force", capture.path, 60, c.name + "_force", env);
    const auto stray = snapshot_diff(before_force, snapshot(roots), {o});
    CHECK_MESSAGE(f.rc == 0, f.err);
    CHECK_FALSE(fs::exists(o / "keep.txt"));
    CHECK(fs::exists(o));
    CHECK_MESSAGE(stray.empty(), "written beside the output:" << join_lines(stray));
  }
  // --series of eval is an output too.
  {
    Batch b(d.path);
    const fs::path s = d.path / "series.csv";
    write_text_file(s, "mine");
    b.expect_failure("eval --series exists",
                     "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) +
                         " --out @OUT@ --series " + q(s.string()),
                     {s.string(), "exists", "--force"});
  }
  // An interrupted campaign leaves only complete run folders and resumes: covered by
  // tests/app/test_campaign.cpp ("slow: campaign runs, resumes after a kill, ...").
}

namespace {

/// The user id and group id of "nobody", or false when the system has none.
bool nobody_ids(unsigned& uid, unsigned& gid) {
  const struct passwd* pw = ::getpwnam("nobody");
  if (pw == nullptr || pw->pw_uid == 0) return false;
  uid = pw->pw_uid;
  gid = pw->pw_gid;
  return true;
}

/// Commands whose output goes to `out_dir`, each refused there with `rc` and `expect`.
void output_cases(Batch& b, const fs::path& work, const fs::path& out_dir, int rc_folder,
                  int rc_file, const std::vector<std::string>& expect_folder,
                  const std::vector<std::string>& expect_file) {
  const fs::path seq = shared_sequence();
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  write_text_file(work / "plan.json", kPlanOk);
  b.expect_failure("simulate", "simulate --no-images --duration 3 --out @OUT@", expect_folder,
                   rc_folder, out_dir / "sim");
  b.expect_failure("inject",
                   "inject --in " + q(seq.string()) + " --faults " +
                       q((work / "plan.json").string()) + " --out @OUT@",
                   expect_folder, rc_folder, out_dir / "inj");
  b.expect_failure("run", run_args(seq), expect_folder, rc_folder, out_dir / "run");
  b.expect_failure("eval --out",
                   "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out @OUT@",
                   expect_file, rc_file, out_dir / "metrics.json");
  b.expect_failure("eval --out and --series",
                   "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) +
                       " --out @OUT@ --series " + q((out_dir / "series.csv").string()),
                   expect_file, rc_file, out_dir / "metrics2.json");
}

/// A mounted file system, unmounted at scope exit.
struct Mount {
  fs::path at;
  bool mounted = false;
  ~Mount() {
    if (mounted) CHECK(std::system(("umount " + q(at.string())).c_str()) == 0);
  }
};

/// Fills the file system of `dir` with one file `name` until `free_bytes` (a multiple of the
/// block size) are left.
void fill_file_system(const fs::path& dir, const std::string& name, std::uintmax_t free_bytes) {
  const std::uintmax_t avail = fs::space(dir).available;
  REQUIRE(avail > free_bytes);
  std::ofstream f(dir / name, std::ios::binary);
  const std::string block(4096, 'x');
  for (std::uintmax_t n = 0; n + free_bytes < avail; n += block.size())
    f.write(block.data(), static_cast<std::streamsize>(
                              std::min<std::uintmax_t>(block.size(), avail - free_bytes - n)));
  f.close();
  REQUIRE(fs::space(dir).available <= free_bytes);
}

}  // namespace

TEST_CASE("hardening: read-only output folder") {
  test::TempDir d("hard_ro");
  shared_sequence();
  const fs::path ro = d.path / "readonly";
  fs::create_directories(ro);
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                          fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  // Root writes into a mode-555 folder anyway: as root, the command runs as "nobody".
  RunEnv env{d.path, "", ""};
  if (::geteuid() == 0) {
    unsigned uid = 0, gid = 0;
    if (!nobody_ids(uid, gid))
      VIFAULT_SKIP("read-only output folder: running as root and no user 'nobody' to run as");
    env.wrapper = "setpriv --reuid=" + std::to_string(uid) + " --regid=" + std::to_string(gid) +
                  " --clear-groups";
    if (std::system((env.wrapper + " true >/dev/null 2>&1").c_str()) != 0)
      VIFAULT_SKIP("read-only output folder: running as root and '"
                   << env.wrapper << "' fails (setpriv from util-linux)");
  }
  // The case would pass vacuously if whoever runs it could write there, or fail for the
  // wrong reason if it could not read the inputs or start the binary.
  const std::string as = env.wrapper.empty() ? "" : env.wrapper + " ";
  REQUIRE_MESSAGE(
      std::system(
          (as + "sh -c " + q(": > " + q((ro / "probe").string())) + " 2>/dev/null").c_str()) != 0,
      "the folder is writable for the command's user");
  REQUIRE(std::system(
              (as + "cat " + q((shared_sequence() / "mav0/imu0/data.csv").string()) + " >/dev/null")
                  .c_str()) == 0);
  REQUIRE(std::system((as + q(exe()) + " --version >/dev/null").c_str()) == 0);
  {
    Batch b(d.path, env);
    // Output folders (AtomicOutputDir) cannot make their temporary sibling: bad input, exit 2.
    // Single files (eval) cannot be opened: a run-time failure, exit 1.
    output_cases(b, d.path, ro, 2, 1,
                 {ro.string(), "cannot create output folder", "Permission denied"},
                 {ro.string(), "cannot open for writing"});
  }
  fs::permissions(ro, fs::perms::owner_all);
}

TEST_CASE("hardening: full file system (small tmpfs)") {
  if (::geteuid() != 0)
    VIFAULT_SKIP("full file system: mounting a small tmpfs needs root (uid " << ::geteuid() << ")");
  test::TempDir d("hard_full");
  shared_sequence();
  Mount m{d.path / "small"};
  fs::create_directories(m.at);
  const std::string mount =
      "mount -t tmpfs -o size=256k,mode=0755 vifault_small " + q(m.at.string());
  if (std::system((mount + " 2>/dev/null").c_str()) != 0)
    VIFAULT_SKIP("full file system: '" << mount << "' failed");
  m.mounted = true;
  // Completely full: every file write fails with ENOSPC (creating folders still works on a
  // tmpfs, so the commands get as far as their first file).
  fill_file_system(m.at, "filler", 0);
  {
    Batch b(d.path);
    output_cases(b, d.path, m.at, 1, 1, {m.at.string(), "write failed"},
                 {m.at.string(), "write failed"});
  }
  // Nearly full (16 KiB left), one case at a time: the small files of a sequence (sensor.yaml,
  // the camera CSVs, 0.1 to 2.7 kB) are written into the partial folder before the IMU CSV
  // (88 kB for 3 s) fails, and the partial folder must go with them; eval's metrics JSON
  // (3.2 kB) fits but its error series (31 kB) does not, and neither may remain.
  fs::remove(m.at / "filler");
  fill_file_system(m.at, "filler", 16 * 1024);
  {
    Batch b(d.path, RunEnv{}, 1);
    const fs::path seq = shared_sequence();
    const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
    REQUIRE(fs::file_size(seq / "mav0/imu0/data.csv") > 16 * 1024);
    write_text_file(d.path / "plan.json", kPlanOk);
    b.expect_failure("simulate (nearly full)", "simulate --no-images --duration 3 --out @OUT@",
                     {m.at.string(), "write failed"}, 1, m.at / "sim");
    b.expect_failure("inject (nearly full)",
                     "inject --in " + q(seq.string()) + " --faults " +
                         q((d.path / "plan.json").string()) + " --out @OUT@",
                     {m.at.string(), "write failed"}, 1, m.at / "inj");
    b.expect_failure("eval --out fits, --series does not (nearly full)",
                     "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) +
                         " --out @OUT@ --series " + q((m.at / "series.csv").string()),
                     {(m.at / "series.csv").string(), "write failed"}, 1, m.at / "metrics.json");
  }
}

TEST_CASE("hardening: file-size limit (RLIMIT_FSIZE) while writing outputs") {
  // `ulimit -f 2`: 2 blocks of 512 bytes (POSIX sh) or of 1024 (bash) per file, so the
  // sensor.yaml files (0.7 kB) get written and every CSV of a 3 s sequence (2.7 to 180 kB), the
  // estimate and eval's metrics JSON (3.2 kB) are too large. Past the limit the kernel sends
  // SIGXFSZ, whose default action kills the binary before it removes its temporary files;
  // vifault ignores it, so the write fails (EFBIG) and is reported.
  test::TempDir d("hard_fsize");
  shared_sequence();
  const fs::path out = d.path / "limited";
  fs::create_directories(out);
  Batch b(d.path, RunEnv{d.path, "ulimit -f 2", ""});
  output_cases(b, d.path, out, 1, 1, {out.string(), "write failed"},
               {out.string(), "write failed"});
}

TEST_CASE("hardening: summary") {
  MESSAGE("hardening cases checked: " << case_count());
  CHECK(case_count() > 0);
}
