#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "metrics_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/metrics/detection.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;
namespace fs = std::filesystem;

namespace {
constexpr TimeNs kT0 = 1'000'000'000'000LL;  // 1000 s

std::string ns(double t_s) { return std::to_string(kT0 + s_to_ns(t_s)); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Fault log: imu_scale on imu [10, 12] s; camera_drop on cam0 [20, 21] and cam1 [20, 21.5];
// camera_freeze on cam0 [40, 41]; imu_noise on imu [50, 52].
std::string events_csv() {
  std::string s = "t_ns,stream,index,fault_id,type,action\n";
  auto row = [&](double t, const char* stream, int idx, const char* id, const char* type,
                 const char* action) {
    s += ns(t) + "," + stream + "," + std::to_string(idx) + "," + id + "," + type + "," + action + "\n";
  };
  row(10.0, "imu", 2000, "s", "imu_scale", "scaled");
  row(11.0, "imu", 2200, "s", "imu_scale", "scaled");
  row(12.0, "imu", 2400, "s", "imu_scale", "scaled");
  row(20.0, "cam0", 400, "d", "camera_drop", "dropped");
  row(20.0, "cam1", 400, "d", "camera_drop", "dropped");
  row(21.0, "cam0", 420, "d", "camera_drop", "dropped");
  row(21.5, "cam1", 430, "d", "camera_drop", "dropped");
  row(40.0, "cam0", 800, "f", "camera_freeze", "frozen");
  row(41.0, "cam0", 820, "f", "camera_freeze", "frozen");
  row(50.0, "imu", 10000, "n", "imu_noise", "noise");
  row(52.0, "imu", 10400, "n", "imu_noise", "noise");
  return s;
}

// Span [0, 100] s. Expected with grace 0.5 s:
// - s: gyro onset 10.2 (imu_scale) .. 12.3 and accel 10.5 .. 13.0: detected, latency 200 ms,
//   time to clear 13.0 - 12 = 1.0 s, kind imu_scale (the first onset) right;
// - d/cam0: cam0 onset 21.3 .. 21.8, inside the grace after 21: latency 1300 ms, clear 0.8 s;
// - d/cam1: nothing on cam1 near it: missed; f: the cam0 interval 39.0 .. 39.6 ends before 40,
//   so it misses f, but lies within f's grace before t0, so it is no false alarm;
// - n: gyro open since 49 .. 52.5 (imu_bias_drift): latency 0, clear 0.5 s, kind wrong;
// - false alarms: cam1 30 .. 31, accel 70 .. 72.5, gyro 90 .. 90.5 (3, 4 s).
std::string detections_csv() {
  std::string s = "t_ns,stream,event,kind,confidence\n" + ns(0) + ",all,start,,0\n";
  auto row = [&](double t, const char* stream, const char* event, const char* kind,
                 const char* conf) {
    s += ns(t) + "," + stream + "," + event + "," + kind + "," + conf + "\n";
  };
  row(10.2, "gyro", "onset", "imu_scale", "0.9");
  row(10.5, "accel", "onset", "imu_bias_drift", "0.6");
  row(12.3, "gyro", "offset", "", "0.1");
  row(13.0, "accel", "offset", "", "0.2");
  row(21.3, "cam0", "onset", "camera_drop", "0.8");
  row(21.8, "cam0", "offset", "", "0.3");
  row(30.0, "cam1", "onset", "unknown", "0.5");
  row(31.0, "cam1", "offset", "", "0.1");
  row(39.0, "cam0", "onset", "camera_noise", "0.7");
  row(39.6, "cam0", "offset", "", "0");
  row(49.0, "gyro", "onset", "imu_bias_drift", "0.55");
  row(52.5, "gyro", "offset", "", "0.2");
  row(70.0, "accel", "onset", "imu_spike", "1");
  row(72.5, "accel", "offset", "", "0");
  row(90.0, "gyro", "onset", "unknown", "0.4");
  row(90.5, "gyro", "offset", "", "0.4");
  s += ns(100) + ",all,end,,0\n";
  return s;
}

const WindowDetection& find(const DetectionScore& s, const std::string& id, const std::string& stream) {
  for (const auto& w : s.windows)
    if (w.window.id == id && w.window.stream == stream) return w;
  FAIL("no window " << id << "/" << stream);
  return s.windows.front();
}
}  // namespace

TEST_CASE("stream fault windows: one per fault_id and stream; the per-id windows unchanged") {
  const auto w = parse_stream_fault_windows(events_csv(), "ev.csv");
  REQUIRE(w.size() == 5);
  CHECK(w[0].id == "s");
  CHECK(w[0].stream == "imu");
  CHECK(w[0].type == "imu_scale");
  CHECK(w[0].t0_ns == kT0 + s_to_ns(10.0));
  CHECK(w[0].t1_ns == kT0 + s_to_ns(12.0));
  CHECK(w[1].id == "d");
  CHECK(w[1].stream == "cam0");
  CHECK(w[1].t1_ns == kT0 + s_to_ns(21.0));
  CHECK(w[2].stream == "cam1");
  CHECK(w[2].t1_ns == kT0 + s_to_ns(21.5));
  CHECK(w[3].id == "f");
  CHECK(w[4].id == "n");
  const auto per_id = parse_fault_windows(events_csv(), "ev.csv");
  REQUIRE(per_id.size() == 4);
  CHECK(per_id[1].id == "d");
  CHECK(per_id[1].t1_ns == kT0 + s_to_ns(21.5));

  CHECK(error_of([] { parse_stream_fault_windows("t_ns,index,fault_id,type\n1,2,a,imu_scale\n", "ev.csv"); })
            .find("ev.csv:1: fault event log header") != std::string::npos);
  const std::string bad_stream = "t_ns,stream,index,fault_id,type,action\n5,imu,1,a,imu_scale,scaled\n6,cam2,1,a,imu_scale,scaled\n";
  CHECK(error_of([&] { parse_stream_fault_windows(bad_stream, "ev.csv"); }).find("ev.csv:3: stream 'cam2'") !=
        std::string::npos);
  CHECK(error_of([] { parse_stream_fault_windows("t_ns,stream,index,fault_id,type,action\n5,imu,1,a,,scaled\n", "ev.csv"); })
            .find("ev.csv:2: empty type") != std::string::npos);
  CHECK(error_of([] { parse_stream_fault_windows("", "ev.csv"); }).find("ev.csv: empty") != std::string::npos);
}

TEST_CASE("detections: parsed into intervals per stream") {
  const DetectionLog log = parse_detections(detections_csv(), "det.csv");
  CHECK(log.start_ns == kT0);
  CHECK(log.end_ns == kT0 + s_to_ns(100.0));
  REQUIRE(log.intervals.size() == 8);
  CHECK(log.intervals[0].stream == "gyro");
  CHECK(log.intervals[0].kind == "imu_scale");
  CHECK(log.intervals[0].onset_ns == kT0 + s_to_ns(10.2));
  CHECK(log.intervals[0].offset_ns == kT0 + s_to_ns(12.3));
  CHECK(log.intervals[0].onset_confidence == doctest::Approx(0.9));
  CHECK(log.intervals[0].offset_confidence == doctest::Approx(0.1));
  CHECK(log.intervals[0].line == 3);
  CHECK(log.intervals[1].stream == "accel");
  CHECK(log.intervals[1].offset_ns == kT0 + s_to_ns(13.0));
}

TEST_CASE("detection score: recall, latency, time to clear, kind accuracy, false alarms, precision") {
  const auto windows = parse_stream_fault_windows(events_csv(), "ev.csv");
  const DetectionLog log = parse_detections(detections_csv(), "det.csv");
  const DetectionScore s = score_detections(log, windows, DetectionScoreOptions{});
  REQUIRE(s.windows.size() == 5);
  CHECK(s.windows_outside_span == 0);

  const auto& ws = find(s, "s", "imu");
  CHECK(ws.detected);
  CHECK(ws.intervals == 2);
  CHECK(ws.latency_ms == doctest::Approx(200.0));
  CHECK(ws.time_to_clear_s == doctest::Approx(1.0));
  CHECK(ws.kind == "imu_scale");
  CHECK(ws.kind_correct);
  const auto& wd0 = find(s, "d", "cam0");
  CHECK(wd0.detected);
  CHECK(wd0.latency_ms == doctest::Approx(1300.0));
  CHECK(wd0.time_to_clear_s == doctest::Approx(0.8));
  CHECK(wd0.kind_correct);
  const auto& wd1 = find(s, "d", "cam1");
  CHECK_FALSE(wd1.detected);
  CHECK(std::isnan(wd1.latency_ms));
  CHECK(std::isnan(wd1.time_to_clear_s));
  CHECK(wd1.kind.empty());
  CHECK_FALSE(find(s, "f", "cam0").detected);
  const auto& wn = find(s, "n", "imu");
  CHECK(wn.detected);
  CHECK(wn.latency_ms == 0.0);  // open before the fault began
  CHECK(wn.time_to_clear_s == doctest::Approx(0.5));
  CHECK(wn.kind == "imu_bias_drift");
  CHECK_FALSE(wn.kind_correct);

  CHECK(s.overall.windows == 5);
  CHECK(s.overall.detected == 3);
  CHECK(s.overall.recall == doctest::Approx(0.6));
  CHECK(s.overall.latency_ms_median == doctest::Approx(200.0));
  CHECK(s.overall.latency_ms_p90 == doctest::Approx(1080.0));  // 200 + 0.8 * (1300 - 200)
  CHECK(s.overall.time_to_clear_s_median == doctest::Approx(0.8));
  CHECK(s.overall.kind_accuracy == doctest::Approx(2.0 / 3.0));

  REQUIRE(s.by_type.size() == 4);
  CHECK(s.by_type.at("camera_drop").windows == 2);
  CHECK(s.by_type.at("camera_drop").recall == doctest::Approx(0.5));
  CHECK(s.by_type.at("camera_drop").latency_ms_median == doctest::Approx(1300.0));
  CHECK(s.by_type.at("camera_freeze").recall == 0.0);
  CHECK(std::isnan(s.by_type.at("camera_freeze").latency_ms_median));
  CHECK(std::isnan(s.by_type.at("camera_freeze").kind_accuracy));
  CHECK(s.by_type.at("imu_noise").kind_accuracy == 0.0);
  CHECK(s.by_type.at("imu_scale").kind_accuracy == 1.0);
  REQUIRE(s.by_stream.size() == 3);
  CHECK(s.by_stream.at("imu").recall == 1.0);
  CHECK(s.by_stream.at("imu").latency_ms_median == doctest::Approx(100.0));
  CHECK(s.by_stream.at("cam0").recall == doctest::Approx(0.5));
  CHECK(s.by_stream.at("cam1").detected == 0);

  CHECK(s.intervals == 8);
  CHECK(s.matched_intervals == 5);
  CHECK(s.precision == doctest::Approx(0.625));
  CHECK(s.false_alarms == 3);
  CHECK(s.false_alarm_s == doctest::Approx(4.0));
  // Widened windows: [9.5, 12.5], [19.5, 22] (cam0 and cam1 united), [39.5, 41.5], [49.5, 52.5].
  CHECK(s.span_s == doctest::Approx(100.0));
  CHECK(s.fault_free_s == doctest::Approx(89.5));
  CHECK(s.false_alarms_per_min == doctest::Approx(3.0 / (89.5 / 60.0)));
  CHECK(s.false_alarm_s_per_min == doctest::Approx(4.0 / (89.5 / 60.0)));
  CHECK(s.by_detection_stream.at("cam1").false_alarms == 1);
  CHECK(s.by_detection_stream.at("accel").false_alarm_s == doctest::Approx(2.5));
  CHECK(s.by_detection_stream.at("gyro").intervals == 3);
  CHECK(s.by_detection_stream.at("gyro").false_alarms == 1);
  CHECK(s.by_detection_stream.at("cam0").false_alarms == 0);
}

TEST_CASE("detection score: no grace, windows outside the span, nothing at all") {
  const auto windows = parse_stream_fault_windows(events_csv(), "ev.csv");
  const DetectionLog log = parse_detections(detections_csv(), "det.csv");
  DetectionScoreOptions o;
  o.grace_s = 0.0;
  const DetectionScore s = score_detections(log, windows, o);
  CHECK(s.overall.detected == 2);  // s and n; the cam0 onset at 21.3 is now late
  CHECK_FALSE(find(s, "d", "cam0").detected);
  CHECK(s.false_alarms == 5);      // and it and the cam0 interval before f are false alarms
  CHECK(s.false_alarm_s == doctest::Approx(4.0 + 0.5 + 0.6));
  CHECK(s.fault_free_s == doctest::Approx(100.0 - 2.0 - 1.5 - 1.0 - 2.0));

  // A window after the end is left out of the windows and counted; the span gets shorter.
  DetectionLog late = log;
  late.end_ns = kT0 + s_to_ns(45.0);
  const DetectionScore sl = score_detections(late, windows, DetectionScoreOptions{});
  CHECK(sl.windows.size() == 4);
  CHECK(sl.windows_outside_span == 1);
  CHECK(sl.fault_free_s == doctest::Approx(45.0 - 3.0 - 2.5 - 2.0));

  // No intervals, no windows: nothing to recall, precision undefined, no false alarms.
  const DetectionLog empty = parse_detections(
      "t_ns,stream,event,kind,confidence\n" + ns(0) + ",all,start,,0\n" + ns(60) + ",all,end,,0\n", "e.csv");
  const DetectionScore se = score_detections(empty, {}, DetectionScoreOptions{});
  CHECK(se.overall.windows == 0);
  CHECK(std::isnan(se.overall.recall));
  CHECK(std::isnan(se.precision));
  CHECK(se.fault_free_s == doctest::Approx(60.0));
  CHECK(se.false_alarms_per_min == 0.0);
  const Json j = to_json(se);
  CHECK(j["overall"]["recall"].is_null());
  CHECK(j["precision"].is_null());
  CHECK(j["false_alarms"]["per_min"] == 0.0);

  // The whole span inside a fault: no fault-free time, so no rate.
  const DetectionScore sf =
      score_detections(empty, {{"x", "imu_noise", "imu", kT0 - s_to_ns(1.0), kT0 + s_to_ns(61.0)}}, o);
  CHECK(sf.fault_free_s == 0.0);
  CHECK(std::isnan(sf.false_alarms_per_min));
  CHECK(sf.overall.recall == 0.0);

  o.grace_s = -1.0;
  CHECK_THROWS_AS(score_detections(log, windows, o), InputError);
}

TEST_CASE("detection score: JSON layout, null for missing numbers, same bytes every time") {
  const auto windows = parse_stream_fault_windows(events_csv(), "ev.csv");
  const DetectionLog log = parse_detections(detections_csv(), "det.csv");
  const Json j = to_json(score_detections(log, windows, DetectionScoreOptions{}));
  CHECK(j.dump() == to_json(score_detections(log, windows, DetectionScoreOptions{})).dump());
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  CHECK(keys == std::vector<std::string>{"options", "start_ns", "end_ns", "span_s", "fault_free_s",
                                         "windows_outside_span", "overall", "by_type", "by_stream",
                                         "intervals", "matched_intervals", "precision",
                                         "false_alarms", "windows"});
  CHECK(j["options"]["grace_s"] == 0.5);
  CHECK(j["overall"]["recall"].get<double>() == doctest::Approx(0.6));
  CHECK(j["by_type"]["camera_freeze"]["latency_ms_median"].is_null());
  CHECK(j["by_type"]["camera_freeze"]["kind_accuracy"].is_null());
  CHECK(j["false_alarms"]["count"] == 3);
  CHECK(j["false_alarms"]["by_stream"]["accel"]["false_alarms"] == 1);
  REQUIRE(j["windows"].size() == 5);
  CHECK(j["windows"][2]["stream"] == "cam1");
  CHECK(j["windows"][2]["latency_ms"].is_null());
  CHECK(j["windows"][0]["t0_s"].get<double>() == doctest::Approx(10.0));
  CHECK(j["windows"][0]["kind"] == "imu_scale");
}

TEST_CASE("detection options: strict, every problem listed, inside the evaluation options") {
  CHECK(parse_detection_score_options(parse_json_text(R"({"grace_s": 1.25})", "o.json"), "o.json").grace_s == 1.25);
  CHECK(error_of([] { parse_detection_score_options(parse_json_text(R"({"grace": 1})", "o.json"), "o.json"); })
            .find("'grace'") != std::string::npos);
  CHECK(error_of([] { parse_detection_score_options(parse_json_text(R"({"grace_s": -1})", "o.json"), "o.json"); })
            .find("grace_s") != std::string::npos);
  DetectionScoreOptions bad;
  bad.grace_s = std::nan("");
  CHECK(bad.validate().size() == 1);
  CHECK(DetectionScoreOptions{}.validate().empty());

  // In EvalOptions: written only when not the default, so existing outputs keep their layout.
  const EvalOptions defaults;
  CHECK_FALSE(to_json(defaults).contains("detection"));
  const EvalOptions e = parse_eval_options(parse_json_text(R"({"detection": {"grace_s": 2}})", "o.json"), "o.json");
  CHECK(e.detection.grace_s == 2.0);
  CHECK(to_json(e)["detection"]["grace_s"] == 2.0);
  CHECK(parse_eval_options(to_json(e), "o.json").detection.grace_s == 2.0);
  CHECK(error_of([] { parse_eval_options(parse_json_text(R"({"detection": {"grace": 2}})", "o.json"), "o.json"); })
            .find("detection.grace") != std::string::npos);
  CHECK(error_of([] { parse_eval_options(parse_json_text(R"({"detection": 2})", "o.json"), "o.json"); })
            .find("detection") != std::string::npos);
  EvalOptions eb;
  eb.detection.grace_s = -2.0;
  const auto traj = test::make_trajectory(10, 10.0);
  CHECK(error_of([&] { evaluate(traj, traj, eb); }).find("detection.grace_s") != std::string::npos);
}

TEST_CASE("detections: strict parsing, each error names file:line") {
  const std::string H = "t_ns,stream,event,kind,confidence\n";
  const std::string S = "100,all,start,,0\n";
  const std::string E = "900,all,end,,0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"t_ns,stream,event,confidence\n" + S + E, "d.csv:1: detections header"},
      {H + S + "200,gyro,begin,imu_scale,0.5\n" + E, "d.csv:3: event 'begin'"},
      {H + S + "200,imu,onset,imu_scale,0.5\n300,imu,offset,,0\n" + E, "d.csv:3: stream 'imu'"},
      {H + S + "2e2,gyro,onset,imu_scale,0.5\n" + E, "d.csv:3: t_ns: '2e2' is not an integer"},
      {H + S + "200,gyro,onset,imu_scale,high\n" + E, "d.csv:3: confidence: 'high' is not a number"},
      {H + S + "200,gyro,onset,imu_scale,1.5\n" + E, "d.csv:3: confidence 1.5 is outside [0, 1]"},
      {H + S + "200,gyro,onset,imu_scale,-0.1\n" + E, "d.csv:3: confidence -0.1"},
      {H + S + "200,gyro,onset,imu_scale,nan\n" + E, "d.csv:3: confidence"},
      {H + S + "200,cam0,offset,,0.5\n" + E, "d.csv:3: offset on cam0 with no open interval"},
      {H + S + "200,gyro,onset,imu_scale,0.5\n200,accel,onset,imu_scale,0.5\n300,gyro,onset,imu_spike,0.5\n" + E,
       "d.csv:5: onset on gyro while the interval opened at line 3 is still open"},
      {H + "200,gyro,onset,imu_scale,0.5\n" + E, "d.csv:2: expected the start row first"},
      {H + S + "200,gyro,onset,imu_scale,0.5\n300,gyro,offset,,0\n", "d.csv:4: no end row"},
      {H, "d.csv:1: no start row"},
      {"", "d.csv:1: empty detections file"},
      {H + S + "300,gyro,onset,imu_scale,0.5\n200,gyro,offset,,0\n" + E, "d.csv:4: t_ns 200 is before"},
      {H + S + "200,gyro,onset,imu_scale,0.5\n" + E, "d.csv:4: end row while the interval on gyro opened at line 3"},
      {H + S + E + "950,gyro,onset,imu_scale,0.5\n", "d.csv:4: a row after the end row (line 3)"},
      {H + S + "200,gyro,onset,imu_scale\n" + E, "d.csv:3: expected 5 fields"},
      {H + "100,all,start,x,0\n" + E, "d.csv:2: a start row has an empty kind"},
      {H + "100,cam0,start,,0\n" + E, "d.csv:2: a start row has stream 'all'"},
      {H + S + "150,all,start,,0\n" + E, "d.csv:3: a second start row (the first is line 2)"},
      {H + S + "200,gyro,onset,,0.5\n300,gyro,offset,,0\n" + E, "d.csv:3: onset on gyro has an empty kind"},
      {H + S + "200,all,onset,imu_scale,0.5\n" + E, "d.csv:3: stream 'all' is not valid"},
      {H + S + "900,all,end,,0\n900,all,end,,0\n", "d.csv:4: a row after the end row (line 3)"},
  };
  for (const auto& c : cases) {
    const std::string& text = c.first;
    const std::string& expected = c.second;
    CAPTURE(text);
    const std::string msg = error_of([&] { parse_detections(text, "d.csv"); });
    CHECK_MESSAGE(msg.find(expected) != std::string::npos, "got: " << msg);
  }
  // Comments, blank lines, spaces around fields, a zero-length interval and ties are fine.
  const DetectionLog ok = parse_detections(
      "# monitor output\n" + H + S + "\n200, gyro ,onset,imu_scale,0.5\n200,gyro,offset,,1\n" + E, "d.csv");
  REQUIRE(ok.intervals.size() == 1);
  CHECK(ok.intervals[0].onset_ns == ok.intervals[0].offset_ns);
  CHECK(error_of([] { read_detections("/nonexistent/detections.csv"); }).find("detections.csv") !=
        std::string::npos);
}

#ifdef VIFAULT_BIN
namespace {
int run_eval(const std::string& args, const fs::path& err) {
  return test::shell_status(std::string(VIFAULT_BIN) + " eval " + args + " >/dev/null 2>" + err.string());
}
}  // namespace

TEST_CASE("vifault eval --detections: detection-only and beside the trajectory metrics") {
  test::TempDir dir("metrics_det_cli");
  const fs::path d = dir.path, err = d / "err.txt";
  write_text_file(d / "ev.csv", events_csv());
  write_text_file(d / "det.csv", detections_csv());
  const std::string det = " --detections " + (d / "det.csv").string();
  const std::string faults = " --faults " + (d / "ev.csv").string();

  REQUIRE(run_eval(det + faults + " --out " + (d / "m.json").string(), err) == 0);
  const Json j = load_json_file(d / "m.json");
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  CHECK(keys == std::vector<std::string>{"schema", "options", "inputs", "detection"});
  CHECK(j["schema"] == "vifault.metrics/1");
  CHECK(j["inputs"]["detections"] == (d / "det.csv").string());
  CHECK(j["detection"]["overall"]["recall"].get<double>() == doctest::Approx(0.6));
  CHECK(j["detection"]["false_alarms"]["count"] == 3);

  // A flag overrides the --config file, which takes the options object's "detection".
  write_text_file(d / "cfg.json", R"({"detection": {"grace_s": 1}})");
  REQUIRE(run_eval(det + faults + " --config " + (d / "cfg.json").string() + " --detection-grace 0 --out " +
                       (d / "m0.json").string(),
                   err) == 0);
  const Json j0 = load_json_file(d / "m0.json");
  CHECK(j0["detection"]["overall"]["detected"] == 2);
  CHECK(j0["options"]["detection"]["grace_s"] == 0.0);

  // With a trajectory pair the detection section comes after the usual ones.
  const auto traj = test::make_trajectory(200, 10.0, kT0);
  write_tum(d / "est.txt", traj);
  write_tum(d / "ref.txt", traj);
  const std::string io = " --est " + (d / "est.txt").string() + " --ref " + (d / "ref.txt").string();
  REQUIRE(run_eval(io + det + faults + " --out " + (d / "mt.json").string(), err) == 0);
  const Json jt = load_json_file(d / "mt.json");
  CHECK(jt.contains("ate"));
  CHECK(jt["fault_windows"].size() == 4);
  CHECK(jt["inputs"]["est"] == (d / "est.txt").string());
  CHECK(jt["detection"]["overall"]["windows"] == 5);
  CHECK(jt["detection"] == j["detection"]);

  // Usage errors and bad input: exit 2, one line, nothing written.
  const fs::path out = d / "bad.json";
  const std::string o = " --out " + out.string();
  CHECK(run_eval(det + o, err) == 2);
  const std::string msg = read_text_file(err);
  CHECK(msg.find("--detections needs --faults") != std::string::npos);
  CHECK(std::count(msg.begin(), msg.end(), '\n') == 1);
  CHECK(run_eval(faults + o, err) == 2);  // neither detections nor trajectories
  CHECK(read_text_file(err).find("--est is required") != std::string::npos);
  write_text_file(d / "bad.csv", "t_ns,stream,event,kind,confidence\n1,all,start,,0\n2,gyro,onset,imu_scale,7\n3,all,end,,0\n");
  CHECK(run_eval(" --detections " + (d / "bad.csv").string() + faults + o, err) == 2);
  CHECK(read_text_file(err).find("bad.csv:3") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}
#endif
