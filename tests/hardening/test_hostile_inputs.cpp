// Hardening against hostile or careless inputs: numbers that are NaN, Inf or out of range on
// the command line and in JSON configs, keys given twice (JSON and YAML), configs from which
// simulate would write what it cannot read back, and the exit status of `vifault run`
// (--eval without ground truth, a filter that never starts, options an external estimator
// does not take). Each refused case checks the contract of docs/inputs.md: exit status 2, one
// `vifault: error:` line naming the option / file / key, and nothing written.
#include <doctest/doctest.h>

#include <algorithm>
#include <map>
#include <set>

#include "hardening_util.hpp"
#include "vifault/core/config.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

std::string run_args(const fs::path& seq, const std::string& extra = "") {
  return "run --in " + q(seq.string()) + " --out @OUT@ --frontend simulated --init truth " + extra;
}

/// The numeric options of a (sub)command as its --help lists them: long name -> type
/// (FLOAT, INT or UINT). CLI11 writes "  -j,--jobs INT   help"; a default or a validator's
/// text follows the type after '=' or ':'.
std::map<std::string, std::string> numeric_options(const std::string& help) {
  std::map<std::string, std::string> out;
  std::istringstream in(help);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream w(line);
    std::string names, type;
    if (!(w >> names >> type) || names.empty() || names[0] != '-') continue;
    type = type.substr(0, type.find_first_of("=:"));
    if (type != "FLOAT" && type != "INT" && type != "UINT") continue;
    std::string name;
    std::istringstream ns(names);
    for (std::string n; std::getline(ns, n, ',');)
      if (n.rfind("--", 0) == 0) name = n;
    if (!name.empty()) out[name] = type;
  }
  return out;
}

}  // namespace

TEST_CASE("hardening: every numeric option refuses NaN, Inf and values out of range") {
  test::TempDir d("hostile_cli");
  const fs::path seq = shared_sequence();
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  // Arguments that let each command reach its options (the numbers are refused while the
  // command line is parsed, before any input is read).
  const std::map<std::string, std::string> base = {
      {"simulate", "simulate --no-images --out @OUT@"},
      {"run", run_args(seq)},
      {"eval", "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out @OUT@"},
      {"inject", "inject --in " + q(seq.string()) + " --faults " + q((d.path / "p.json").string()) +
                     " --out @OUT@"},
      {"campaign", "campaign " + q((d.path / "c.json").string()) + " --out @OUT@ --cache " +
                       q((d.path / "cache").string())},
      {"campaign merge", "campaign merge --out @OUT@ " + q((d.path / "shard").string())},
      {"demo", "demo --campaign " + q((d.path / "camp").string()) + " --out @OUT@"},
      {"report", "report " + q((d.path / "camp").string())},
      {"export kalibr", "export kalibr --in " + q(seq.string()) + " --out @OUT@"},
  };
  // Every numeric option of every command, found in its --help: an option added later is
  // covered without touching this test.
  std::map<std::string, std::map<std::string, std::string>> found;
  for (const auto& entry : base) {
    const std::string& cmd = entry.first;  // not a structured binding: doctest's macros capture it
    const Result h = run_vifault(cmd + " --help", d.path, 60, "help");
    REQUIRE_MESSAGE(h.rc == 0, cmd << ": " << h.err);
    found[cmd] = numeric_options(h.out);
  }
  // The parse of --help sees the options the review named (so that it cannot pass empty).
  CHECK(found["eval"].count("--detection-grace") == 1);
  CHECK(found["eval"].count("--max-dt") == 1);
  CHECK(found["eval"].count("--offset") == 1);
  CHECK(found["eval"].count("--align-first") == 1);
  CHECK(found["simulate"].count("--duration") == 1);
  CHECK(found["simulate"].count("--seed") == 1);
  CHECK(found["run"].count("--seed") == 1);
  CHECK(found["campaign"].count("--jobs") == 1);
  CHECK(found["demo"].count("--start") == 1);
  CHECK(found["demo"].count("--duration") == 1);

  Batch b(d.path);
  int options = 0;
  for (const auto& [cmd, opts] : found) {
    for (const auto& [name, type] : opts) {
      ++options;
      // What CLI11 alone accepts: NaN and Inf for a double (strtold), a value beyond the
      // type's range (clamped), "-1" for an unsigned (read as 2^64-1), hexadecimal.
      std::vector<std::string> bad = {"1e999", "99999999999999999999999", "0x10"};
      if (type == "FLOAT") {
        for (const char* v : {"nan", "NaN", "inf", "-inf", "-1e999", "infinity"}) bad.push_back(v);
      } else if (type == "UINT") {
        bad.push_back("-1");
      }
      for (const auto& v : bad)
        b.expect_failure(cmd + " " + name + " " + v, base.at(cmd) + " " + name + " " + q(v),
                         {name, "'" + v + "'"});
    }
  }
  CHECK(options >= 10);
  // Out of range for the option, although a finite number.
  auto bad_value = [&](const std::string& cmd, const std::string& opt, const std::string& v) {
    b.expect_failure(cmd + " " + opt + " " + v, base.at(cmd) + " " + opt + " " + q(v),
                     {opt, "out of range"});
  };
  bad_value("eval", "--max-dt", "-1");
  bad_value("eval", "--max-dt", "1e300");  // its nanoseconds overflow int64
  bad_value("eval", "--offset", "1e12");
  bad_value("eval", "--growth-window", "0");
  bad_value("eval", "--divergence-threshold", "-5");
  bad_value("eval", "--detection-grace", "-0.5");
  bad_value("eval", "--detection-grace", "7200");
  bad_value("eval", "--align-first", "0");  // was taken as "not given"
  bad_value("eval", "--align-first", "-3");
  bad_value("simulate", "--duration", "1e-9");
  bad_value("simulate", "--duration", "0");
  bad_value("simulate", "--duration", "-1");
  bad_value("simulate", "--seed", "-1");
  bad_value("simulate", "--seed", "18446744073709551616");
  bad_value("run", "--seed", "-5");
  bad_value("campaign", "--jobs", "0");
  bad_value("campaign", "--jobs", "-2");
  bad_value("demo", "--start", "-5");  // -1 was the sentinel of "not given"
  bad_value("demo", "--duration", "0");
  b.run();

  // The boundaries themselves are accepted, and an octal-looking "010" is ten.
  const Result ok =
      run_vifault("eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --out " +
                      q((d.path / "m.json").string()) +
                      " --max-dt 0 --detection-grace 3600 --offset -0 --align-first 010",
                  d.path, 60, "ok");
  CHECK_MESSAGE(ok.rc == 0, ok.err);
  if (ok.rc == 0) {
    const Json m = load_json_file(d.path / "m.json");
    CHECK(m["options"]["align_fit"]["first_n"] == 10);
    CHECK(m["options"]["max_dt_s"] == 0.0);
  }
}

TEST_CASE("hardening: numbers in JSON configs that would overflow what they become") {
  test::TempDir d("hostile_json_num");
  Batch b(d.path);
  const fs::path seq = shared_sequence();
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  int n = 0;
  auto file = [&](const std::string& text) {
    const fs::path f = d.path / ("c" + std::to_string(n++) + ".json");
    write_text_file(f, text);
    return f;
  };
  // Estimator files: memory_mb becomes an rlim_t of bytes (1e14 MiB wrapped to a tiny limit).
  const std::string est = R"({"name": "x", "command": ["true"], "trajectory": "t.tum", )";
  for (const std::string& v :
       {std::string(R"("memory_mb": 1e14)"), std::string(R"("memory_mb": 1e300)"),
        std::string(R"("timeout_s": 1e300)")}) {
    const fs::path f = file(est + v + "}");
    const std::string key = v.substr(1, v.find('"', 1) - 1);
    b.expect_failure("estimator " + v,
                     "run --in " + q(seq.string()) + " --out @OUT@ --estimator " + q(f.string()),
                     {f.string(), "'" + key + "'"});
  }
  // Evaluation options: seconds become int64 nanoseconds.
  for (const std::string& v :
       {std::string(R"("max_dt_s": 1e300)"), std::string(R"("offset_s": 1e300)"),
        std::string(R"("growth_window_s": 1e300)"), std::string(R"("rpe_deltas": ["1e300s"])"),
        std::string(R"("fault": {"pre_window_s": 1e300})"),
        std::string(R"("fault": {"recover_hold_s": 1e300})")}) {
    const fs::path f = file("{" + v + "}");
    std::string key = v.substr(1, v.find('"', 1) - 1);
    if (key == "fault") key = v.substr(11, v.find('"', 11) - 11);
    b.expect_failure("eval options " + v,
                     "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --config " +
                         q(f.string()) + " --out @OUT@",
                     {f.string(), key});
  }
  // The filter's durations (also nanoseconds beside a time stamp).
  for (const char* k : {"imu_gap_max_s", "static_window_s", "static_init_timeout_s"}) {
    const fs::path f = file(std::string(R"({"msckf": {")") + k + R"(": 1e300}})");
    b.expect_failure(std::string("vio ") + k, run_args(seq, "--vio " + q(f.string())),
                     {f.string(), k, "1e9] s"});
  }
  // Simulate: values from which a sample overflows to Inf (then refused by every reader).
  auto sim = [&](const std::string& what, const std::string& body, const std::string& key) {
    const fs::path f = file(R"({"duration_s": 1, )" + body + "}");
    b.expect_failure("simulate " + what,
                     "simulate --no-images --config " + q(f.string()) + " --out @OUT@",
                     {f.string(), key});
  };
  sim("vibration accel RMS 1e308", R"("imu": {"vibration": {"accel_rms_m_s2": 1e308}})",
      "imu.vibration.accel_rms_m_s2");
  sim("vibration gyro RMS 1e6", R"("imu": {"vibration": {"gyro_rms_rad_s": 1e6}})",
      "imu.vibration.gyro_rms_rad_s");
  sim("scale 1e300", R"("imu": {"accel": {"scale": [1e300, 0, 0]}})", "imu.accel.scale");
  sim("bias 1e308", R"("imu": {"gyro": {"bias_init": [1e308, 0, 0]}})", "imu.gyro.bias_init");
  sim("turn-on sigma 1e300", R"("imu": {"gyro": {"turn_on_sigma": 1e300}})",
      "imu.gyro.turn_on_sigma");
  sim("saturation 1e300", R"("imu": {"accel": {"saturation": 1e300}})", "imu.accel.saturation");
  sim("resolution 1e300", R"("imu": {"accel": {"resolution": 1e300}})", "imu.accel.resolution");
  {
    // 7 days at 10 kHz: 6e9 samples to hold in memory (it failed with bad_alloc, exit 1).
    const fs::path f = file(R"({"duration_s": 604800, "imu": {"rate_hz": 10000}})");
    b.expect_failure("simulate 6e9 IMU samples",
                     "simulate --no-images --config " + q(f.string()) + " --out @OUT@",
                     {f.string(), "'duration_s' and 'imu.rate_hz'", "IMU samples"});
  }
  sim("start time at the int64 end", R"("start_time_ns": 9223372036854775807)", "start_time_ns");
  sim("box corner 1e300", R"("trajectory": {"box_max_m": [1e300, 3, 3]})", "trajectory.box_max_m");
  // A trajectory file to replay: read_trajectory keeps NaN poses (for eval), simulate may not.
  std::string tum;
  for (int i = 0; i <= 20; ++i)
    tum += std::to_string(i * 0.1) + (i == 7 ? " nan 0 1 0 0 0 1\n" : " 0 0 1 0 0 0 1\n");
  write_text_file(d.path / "nan.tum", tum);
  b.expect_failure("simulate along a trajectory with a NaN pose",
                   "simulate --no-images --duration 1 --trajectory " +
                       q((d.path / "nan.tum").string()) + " --out @OUT@",
                   {(d.path / "nan.tum").string(), "pose 8", "not finite"});
  std::string far = tum;
  far.replace(far.find(" nan "), 5, " 1e300 ");
  write_text_file(d.path / "far.tum", far);
  b.expect_failure("simulate along a trajectory 1e300 m away",
                   "simulate --no-images --duration 1 --trajectory " +
                       q((d.path / "far.tum").string()) + " --out @OUT@",
                   {(d.path / "far.tum").string(), "pose 8", "1e6 m"});
}

TEST_CASE("hardening: simulate writes only what run and inject read back") {
  // The most extreme config simulate accepts: every bounded value at its bound.
  test::TempDir d("hostile_sim_extreme");
  write_text_file(d.path / "extreme.json", R"({"duration_s": 2,
    "imu": {"vibration": {"accel_rms_m_s2": 1000, "gyro_rms_rad_s": 100},
            "gyro": {"bias_init": [1000, -1000, 1000], "scale": [1, -1, 1], "turn_on_sigma": 1000,
                     "saturation": 1000000},
            "accel": {"bias_init": [-1000, 1000, -1000], "scale": [-1, 1, 1], "turn_on_sigma": 1000,
                      "resolution": 1000}}})");
  const fs::path seq = d.path / "seq";
  const Result s =
      run_vifault("simulate --no-images --config " + q((d.path / "extreme.json").string()) +
                      " --out " + q(seq.string()),
                  d.path, 120, "sim");
  REQUIRE_MESSAGE(s.rc == 0, s.err);
  write_text_file(
      d.path / "plan.json",
      R"({"seed": 1, "faults": [{"id": "d", "type": "camera_drop", "start": {"time_s": 0.5}, "duration": {"frames": 2}}]})");
  const Result inj =
      run_vifault("inject --in " + q(seq.string()) + " --faults " +
                      q((d.path / "plan.json").string()) + " --out " + q((d.path / "inj").string()),
                  d.path, 120, "inj");
  CHECK_MESSAGE(inj.rc == 0, inj.err);
  // Read back by run: whatever the filter makes of it, never an input error (status 2).
  const Result run =
      run_vifault("run --in " + q(seq.string()) + " --out " + q((d.path / "run").string()) +
                      " --frontend simulated --init truth --eval",
                  d.path, 300, "run");
  CHECK_MESSAGE((run.rc == 0 || run.rc == 3), run.err);
  CHECK(count_error_lines(run.err) == 0);
}

TEST_CASE("hardening: keys given twice in JSON configs and YAML files") {
  test::TempDir d("hostile_dup");
  Batch b(d.path);
  const fs::path seq = shared_sequence();
  const fs::path gt = seq / "mav0/state_groundtruth_estimate0/data.csv";
  int n = 0;
  auto file = [&](const std::string& text) {
    const fs::path f = d.path / ("c" + std::to_string(n++) + ".json");
    write_text_file(f, text);
    return f;
  };
  {
    const fs::path f = file("{\"duration_s\": 2,\n \"duration_s\": 3}");
    b.expect_failure("simulate config",
                     "simulate --no-images --config " + q(f.string()) + " --out @OUT@",
                     {f.string() + ":2", "'duration_s' given twice"});
  }
  {
    const fs::path f = file("{\"msckf\": {\"max_clones\": 10,\n\n  \"max_clones\": 20}}");
    b.expect_failure("--vio", run_args(seq, "--vio " + q(f.string())),
                     {f.string() + ":3", "'msckf.max_clones' given twice"});
  }
  {
    const fs::path f =
        file(R"({"seed": 1, "faults": [{"id": "d", "type": "camera_drop", "type": "imu_dropout",
      "start": {"time_s": 0.5}, "duration": {"frames": 2}}]})");
    b.expect_failure(
        "fault plan",
        "inject --in " + q(seq.string()) + " --faults " + q(f.string()) + " --out @OUT@",
        {f.string() + ":1", "'faults[0].type' given twice"});
    b.expect_failure("fault plan of run", run_args(seq, "--faults " + q(f.string())),
                     {f.string() + ":1", "'faults[0].type' given twice"});
  }
  {
    const fs::path f = file(R"({"max_dt_s": 0.01, "max_dt_s": 5})");
    b.expect_failure("eval options",
                     "eval --est " + q(gt.string()) + " --ref " + q(gt.string()) + " --config " +
                         q(f.string()) + " --out @OUT@",
                     {f.string() + ":1", "'max_dt_s' given twice"});
  }
  {
    const fs::path f = file(R"({"name": "x", "name": "y", "families": []})");
    b.expect_failure(
        "campaign file",
        "campaign " + q(f.string()) + " --out @OUT@ --cache " + q((d.path / "cache").string()),
        {f.string() + ":1", "'name' given twice"});
  }
  {
    const fs::path f = file(
        R"({"name": "x", "command": ["true"], "trajectory": "t.tum", "env": {"A": "1", "A": "2"}})");
    b.expect_failure("estimator file",
                     "run --in " + q(seq.string()) + " --out @OUT@ --estimator " + q(f.string()),
                     {f.string() + ":1", "'env.A' given twice"});
  }
  // Files of a sequence: vifault.json and the sensor.yaml files.
  int k = 0;
  auto seq_case = [&](const std::string& what, const std::string& rel, const std::string& from,
                      const std::string& to, const std::string& key) {
    const fs::path s = copy_sequence(d.path, "s" + std::to_string(k++));
    replace_text(s / rel, from, to);
    b.expect_failure(what, run_args(s), {(s / rel).string() + ":", "'" + key + "' given twice"});
  };
  seq_case("vifault.json", "vifault.json", "\"has_images\": false",
           "\"has_images\": false, \"has_images\": true", "has_images");
  seq_case("camera sensor.yaml", "mav0/cam0/sensor.yaml",
           "\nrate_hz:", "\nrate_hz: 200\nrate_hz:", "rate_hz");
  seq_case("camera sensor.yaml, nested", "mav0/cam1/sensor.yaml", "  rows: 4\n",
           "  rows: 4\n  rows: 4\n", "T_BS.rows");
  seq_case("IMU sensor.yaml", "mav0/imu0/sensor.yaml", "\ngyroscope_noise_density:",
           "\ngyroscope_noise_density: 1\ngyroscope_noise_density:", "gyroscope_noise_density");
}

TEST_CASE(
    "hardening: vifault run refuses up front what it cannot do, and says when it made nothing") {
  test::TempDir d("hostile_run");
  const fs::path seq = shared_sequence();
  write_text_file(d.path / "est.json",
                  R"({"name": "x", "command": ["true"], "trajectory": "t.tum"})");
  const std::string ext = " --estimator " + q((d.path / "est.json").string());
  write_text_file(d.path / "vio.json", R"({"msckf": {}})");
  {
    Batch b(d.path);
    // --eval without ground truth: refused before the filter runs, naming the file.
    const fs::path no_gt = copy_sequence(d.path, "no_gt");
    const fs::path gt_file = no_gt / "mav0/state_groundtruth_estimate0/data.csv";
    fs::remove(gt_file);
    b.expect_failure("--eval, ground truth missing", run_args(no_gt, "--eval"),
                     {gt_file.string(), "--eval"});
    b.expect_failure("--eval, ground truth missing (estimator)",
                     "run --in " + q(no_gt.string()) + " --out @OUT@ --eval" + ext,
                     {gt_file.string(), "--eval"});
    const fs::path empty_gt = copy_sequence(d.path, "empty_gt");
    const fs::path eg = empty_gt / "mav0/state_groundtruth_estimate0/data.csv";
    write_text_file(eg, line_of(eg, 1) + "\n");
    b.expect_failure("--eval, ground truth header only", run_args(empty_gt, "--eval"),
                     {eg.string(), "no ground-truth poses", "--eval"});
    b.expect_failure("--init truth, ground truth missing", run_args(no_gt),
                     {gt_file.string(), "--init truth"});
    // Options of our filter with an external estimator: refused, not silently dropped.
    for (const std::string& opt :
         {std::string("--vio ") + q((d.path / "vio.json").string()), std::string("--resilience on"),
          std::string("--init static"), std::string("--frontend simulated"),
          std::string("--seed 3"), std::string("--frame-store ") + q((d.path / "fs").string()),
          std::string("--no-gyro-prior")}) {
      const std::string name = opt.substr(0, opt.find(' '));
      b.expect_failure("external estimator with " + name,
                       "run --in " + q(seq.string()) + " --out @OUT@" + ext + " " + opt,
                       {name, "internal estimator only"});
    }
  }
  // The same options with --estimator internal are taken.
  const Result internal =
      run_vifault("run --in " + q(seq.string()) + " --out " + q((d.path / "int").string()) +
                      " --frontend simulated --init truth --seed 3 --estimator internal "
                      "--resilience on --vio " +
                      q((d.path / "vio.json").string()),
                  d.path, 120, "internal");
  CHECK_MESSAGE(internal.rc == 0, internal.err);

  // A filter that never initializes: exit 3 and one line, with or without --eval (it was 0
  // without and 3 with), the complete run folder written.
  const fs::path seq6 = d.path / "seq6";
  REQUIRE(
      run_vifault("simulate --duration 6 --no-images --out " + q(seq6.string()), d.path, 120, "s6")
          .rc == 0);
  write_text_file(d.path / "drift.json",
                  R"({"seed": 1, "faults": [{"id": "d", "type": "imu_bias_drift",
      "start": {"sample": 0}, "duration": "end", "gyro_rate": 0.1}]})");
  for (const std::string& eval : {std::string(""), std::string(" --eval")}) {
    const fs::path out = d.path / ("noinit" + std::to_string(eval.size()));
    const Result r =
        run_vifault("run --in " + q(seq6.string()) + " --out " + q(out.string()) +
                        " --init static --faults " + q((d.path / "drift.json").string()) + eval,
                    d.path, 300, "noinit");
    INFO("eval: '" << eval << "' stderr: " << r.err);
    CHECK(r.rc == 3);
    CHECK(r.err.find("vifault: run: no estimate") != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(fs::exists(out / "health.csv"));
    CHECK(fs::exists(out / "estimate.tum"));
    CHECK(fs::exists(out / "metrics.json") == !eval.empty());
  }
}
