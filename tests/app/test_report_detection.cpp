// The report's fault-detection tables and its mitigation off/on table (docs/campaigns.md, the
// report): the test writes small campaign output folders by hand (results.json, each run's
// estimate.tum and metrics.json with a `detection` section of known numbers, the sequence's
// ground truth), runs `vifault report` on them and checks the page and summary.json: the
// windows pooled per fault type and per family with the false alarms per fault-free minute,
// each resilience pass apart, the ATE off beside on; an external estimator's rows say it has
// no fault monitors; a campaign without detection sections gets a note instead of the tables.
#include <doctest/doctest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "results_util.hpp"
#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;
using namespace vifault::test;

namespace {

struct FakeRun {
  std::string id, family, label, estimator, resilience;
  double ate_vs_baseline_m;
  Json detection;  // null: metrics.json without a detection section
};

// One fault window of metrics.json detection.windows[] (undetected: latency < 0).
Json window(const std::string& type, const std::string& stream, double latency_ms, double ttc_s,
            const std::string& kind) {
  const bool detected = latency_ms >= 0;
  return Json{{"id", type},
              {"type", type},
              {"stream", stream},
              {"detected", detected},
              {"intervals", detected ? 1 : 0},
              {"latency_ms", detected ? Json(latency_ms) : Json(nullptr)},
              {"time_to_clear_s", detected ? Json(ttc_s) : Json(nullptr)},
              {"kind", detected ? kind : ""},
              {"kind_correct", detected && kind == type}};
}

Json detection(std::vector<Json> windows, int false_alarms, double false_alarm_s,
               double fault_free_s) {
  return Json{{"fault_free_s", fault_free_s},
              {"false_alarms", {{"count", false_alarms}, {"total_s", false_alarm_s}}},
              {"windows", windows}};
}

void write_file(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  write_text_file(file, text);
}

std::string run_dir_name(const std::string& id) {
  std::string s = id;
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  return s;
}

// A campaign output folder as `vifault campaign` leaves it, reduced to what the report reads:
// results.json, sequence.txt (a sequence folder with a 5 s ground truth), and per run its
// estimate.tum (the truth, offset by the run's ATE) and metrics.json.
void write_campaign(const fs::path& out, const std::vector<FakeRun>& runs, const Json& estimators,
                    const Json& resilience) {
  const fs::path seq = out / "seq";
  std::string gt = "#timestamp,p_x,p_y,p_z\n";
  std::string tum;
  const long long t0 = 1403715273000000000LL;
  for (int i = 0; i < 50; ++i) {
    const double x = 0.1 * i, y = 0.05 * i * i * 0.01;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%lld,%.6f,%.6f,1.0\n", t0 + i * 100000000LL, x, y);
    gt += buf;
  }
  write_file(seq / "mav0" / "state_groundtruth_estimate0" / "data.csv", gt);
  write_file(out / "sequence.txt", seq.string() + "\n");
  Json rows = Json::array();
  for (const auto& r : runs) {
    Json row = {{"id", r.id},
                {"family", r.family},
                {"label", r.label},
                {"seed", 0},
                {"params", Json::object()},
                {"ate_m", r.ate_vs_baseline_m},
                {"ate_vs_baseline_m", r.ate_vs_baseline_m},
                {"rpe_vs_baseline_m", r.ate_vs_baseline_m / 10},
                {"diverged", false},
                {"estimator", r.estimator},
                {"status", "ok"},
                {"pose_coverage", 1.0},
                {"first_pose_s", 0.0}};
    if (!r.resilience.empty()) row["resilience"] = r.resilience;
    rows.push_back(row);
    const fs::path dir = out / "runs" / run_dir_name(r.id);
    std::string est;
    for (int i = 0; i < 50; ++i) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%.9f %.6f %.6f %.6f 0 0 0 1\n", (t0 + i * 100000000LL) * 1e-9,
                    0.1 * i + r.ate_vs_baseline_m * (i % 2 ? 1 : -1), 0.05 * i * i * 0.01, 1.0);
      est += buf;
    }
    write_file(dir / "estimate.tum", est);
    Json metrics = {{"schema", "vifault.metrics/1"}};
    if (!r.detection.is_null()) metrics["detection"] = r.detection;
    write_file(dir / "metrics.json", metrics.dump(1) + "\n");
  }
  Json res = {{"campaign", "detection_fake"},
              {"description", "written by the test"},
              {"init", "truth"},
              {"frontend", "simulated"},
              {"estimators", estimators}};
  if (!resilience.is_null()) res["resilience"] = resilience;
  res["runs"] = rows;
  write_file(out / "results.json", res.dump(1) + "\n");
}

int report(const fs::path& out) {
  return test::shell_status(std::string(VIFAULT_EXE) + " report " + out.string() + " >" +
                            (out / "report.log").string() + " 2>&1");
}

// The body rows of the table with this id: the <td> cells of each row, unescaped.
std::vector<std::vector<std::string>> rows_of(const std::string& html, const std::string& id) {
  const auto t0 = html.find("<table id='" + id + "'>");
  REQUIRE_MESSAGE(t0 != std::string::npos, "the page has no table " << id);
  const std::string table = html.substr(t0, html.find("</table>", t0) - t0);
  std::vector<std::vector<std::string>> out;
  for (auto tr = table.find("<tr>"); tr != std::string::npos; tr = table.find("<tr>", tr + 1)) {
    const std::string row = table.substr(tr, table.find("</tr>", tr) - tr);
    std::vector<std::string> cells;
    for (auto p = row.find("<td"); p != std::string::npos; p = row.find("<td", p + 1)) {
      const auto b = row.find('>', p) + 1;
      cells.push_back(html_unescape(row.substr(b, row.find("</td>", b) - b)));
    }
    if (!cells.empty()) out.push_back(cells);
  }
  return out;
}

std::string joined(const std::vector<std::string>& cells) {
  std::string s;
  for (const auto& c : cells) s += c + " | ";
  return s;
}
std::string cells(std::initializer_list<std::string> c) { return joined(c); }

}  // namespace

TEST_CASE(
    "report: fault detection per fault type and per family with the false alarms, each "
    "resilience pass apart, and the ATE with the mitigation off beside on") {
  test::TempDir d("report_det");
  const fs::path out = d.path / "camp";
  std::vector<FakeRun> runs;
  for (const std::string v : {"off", "on"}) {
    const std::string p = "resilience-" + v + "/";
    const bool on = v == "on";
    // camera_drop, two seeds: 4 windows, 3 detected (latency 0, 50, 100 ms; clear 0.1, 0.2,
    // 0.3 s; one kind wrong), 3 false alarms for 2 s in 60 s fault-free.
    runs.push_back({p + "baseline", "baseline", "fault-free", "internal", v, 0.0, Json(nullptr)});
    runs.push_back({p + "camera_drop/short-s1", "camera_drop", "short", "internal", v,
                    on ? 0.01 : 0.02,
                    detection({window("camera_drop", "cam0", 0, 0.1, "camera_drop"),
                               window("camera_drop", "cam1", 50, 0.2, "unknown")},
                              1, 0.5, 30)});
    runs.push_back({p + "camera_drop/short-s2", "camera_drop", "short", "internal", v,
                    on ? 0.03 : 0.04,
                    detection({window("camera_drop", "cam0", 100, 0.3, "camera_drop"),
                               window("camera_drop", "cam1", -1, 0, "")},
                              2, 1.5, 30)});
    // imu_scale: detected after 25 ms (10 ms with the mitigation on), no false alarm.
    runs.push_back({p + "imu_scale/5x", "imu_scale", "5x", "internal", v, on ? 0.005 : 12.5,
                    detection({window("imu_scale", "imu", on ? 10 : 25, 0.05, "imu_scale")}, 0,
                              0.0, 60)});
  }
  write_campaign(out, runs, Json::parse(R"([{"name": "internal", "internal": true}])"),
                 Json{"off", "on"});
  REQUIRE_MESSAGE(report(out) == 0, read_text_file(out / "report.log"));
  const std::string html = read_text_file(out / "report" / "index.html");

  // Per fault type, each pass its own rows (types sorted).
  const auto by_type = rows_of(html, "detection-type");
  REQUIRE(by_type.size() == 4);
  CHECK(joined(by_type[0]) == cells({"internal resilience-off", "camera_drop", "4", "3", "75.0%",
                             "50.0 ms", "90.0 ms", "0.20 s", "66.7%"}));
  CHECK(joined(by_type[1]) == cells({"internal resilience-off", "imu_scale", "1", "1", "100.0%",
                             "25.0 ms", "25.0 ms", "0.05 s", "100.0%"}));
  CHECK(joined(by_type[2]) == cells({"internal resilience-on", "camera_drop", "4", "3", "75.0%",
                             "50.0 ms", "90.0 ms", "0.20 s", "66.7%"}));
  CHECK(joined(by_type[3]) == cells({"internal resilience-on", "imu_scale", "1", "1", "100.0%",
                             "10.0 ms", "10.0 ms", "0.05 s", "100.0%"}));

  // Per family, with the false alarms (3 in 60 s fault-free: 3.00 per minute), and over all
  // families (latencies 0, 25, 50, 100: median 37.5, p90 85; 3 in 120 s: 1.50 per minute).
  const auto by_fam = rows_of(html, "detection-family");
  REQUIRE(by_fam.size() == 6);
  const std::string off = "internal resilience-off";
  CHECK(joined(by_fam[0]) == cells({off, "camera_drop", "2", "4", "3", "75.0%", "50.0 ms", "90.0 ms",
                            "0.20 s", "66.7%", "3", "2.00 s", "60.00 s", "3.00"}));
  CHECK(joined(by_fam[1]) == cells({off, "imu_scale", "1", "1", "1", "100.0%", "25.0 ms", "25.0 ms",
                            "0.05 s", "100.0%", "0", "0.00 s", "60.00 s", "0.00"}));
  CHECK(joined(by_fam[2]) == cells({off, "all families", "3", "5", "4", "80.0%", "37.5 ms", "85.0 ms",
                            "0.15 s", "75.0%", "3", "2.00 s", "120.00 s", "1.50"}));
  CHECK(by_fam[5][0] == "internal resilience-on");
  CHECK(by_fam[5][1] == "all families");
  CHECK(by_fam[5][6] == "30.0 ms");  // latencies 0, 10, 50, 100

  // The ATE against the baseline of each pass, off beside on (median, min-max over seeds).
  const auto res = rows_of(html, "resilience");
  REQUIRE(res.size() == 2);
  CHECK(joined(res[0]) == cells({"camera_drop", "short", "2", "3.00 cm (2.00 cm\xE2\x80\x93" "4.00 cm)",
                         "2.00 cm (1.00 cm\xE2\x80\x93" "3.00 cm)", "0.667"}));
  CHECK(joined(res[1]) == cells({"imu_scale", "5x", "1", "12.50 m", "0.50 cm", "0.0004"}));

  // summary.json: the same rows as numbers.
  const Json s = load_json_file(out / "report" / "summary.json");
  const Json& det = s["detection"];
  REQUIRE(det["by_type"].size() == 4);
  CHECK(det["by_type"][0]["estimator"] == off);
  CHECK(det["by_type"][0]["type"] == "camera_drop");
  CHECK(det["by_type"][0]["windows"] == 4);
  CHECK(det["by_type"][0]["detected"] == 3);
  CHECK(det["by_type"][0]["recall"].get<double>() == doctest::Approx(0.75));
  CHECK(det["by_type"][0]["latency_ms_median"].get<double>() == doctest::Approx(50));
  CHECK(det["by_type"][0]["latency_ms_p90"].get<double>() == doctest::Approx(90));
  CHECK(det["by_type"][0]["time_to_clear_s_median"].get<double>() == doctest::Approx(0.2));
  CHECK(det["by_type"][0]["kind_accuracy"].get<double>() == doctest::Approx(2.0 / 3));
  REQUIRE(det["by_family"].size() == 4);
  CHECK(det["by_family"][0]["family"] == "camera_drop");
  CHECK(det["by_family"][0]["false_alarms"] == 3);
  CHECK(det["by_family"][0]["false_alarm_s"].get<double>() == doctest::Approx(2.0));
  CHECK(det["by_family"][0]["fault_free_s"].get<double>() == doctest::Approx(60.0));
  CHECK(det["by_family"][0]["false_alarms_per_min"].get<double>() == doctest::Approx(3.0));
  REQUIRE(det["overall"].size() == 2);
  CHECK(det["overall"][0]["runs"] == 3);
  CHECK(det["overall"][0]["false_alarms_per_min"].get<double>() == doctest::Approx(1.5));
  CHECK(det["overall"][1]["estimator"] == "internal resilience-on");
  CHECK(det["overall"][1]["latency_ms_median"].get<double>() == doctest::Approx(30));
  REQUIRE(s["resilience"].size() == 2);
  CHECK(s["resilience"][1]["family"] == "imu_scale");
  CHECK(s["resilience"][1]["off"]["ate_vs_baseline_m"].get<double>() == doctest::Approx(12.5));
  CHECK(s["resilience"][1]["on"]["ate_vs_baseline_m"].get<double>() == doctest::Approx(0.005));
  CHECK(s["resilience"][1]["on_over_off"].get<double>() == doctest::Approx(0.0004));

  // The same folder gives the same page.
  REQUIRE(report(out) == 0);
  CHECK(read_text_file(out / "report" / "index.html") == html);
}

TEST_CASE(
    "report: an external estimator's detection rows say it has no fault monitors; a campaign "
    "without detection sections gets a note instead of the tables") {
  test::TempDir d("report_det_none");
  const Json ests = Json::parse(R"([{"name": "internal", "internal": true},
    {"name": "ext", "command": ["/bin/true"], "file": "ext.json", "timeout_s": 5}])");
  const Json one_window =
      detection({window("imu_dropout", "imu", 50, 0.25, "imu_dropout")}, 1, 0.1, 30);
  {
    const fs::path out = d.path / "two";
    write_campaign(out,
                   {{"internal/baseline", "baseline", "fault-free", "internal", "", 0, nullptr},
                    {"internal/imu_dropout/1s", "imu_dropout", "1s", "internal", "", 0.2,
                     one_window},
                    {"ext/baseline", "baseline", "fault-free", "ext", "", 0, nullptr},
                    {"ext/imu_dropout/1s", "imu_dropout", "1s", "ext", "", 0.3, nullptr}},
                   ests, nullptr);
    REQUIRE_MESSAGE(report(out) == 0, read_text_file(out / "report.log"));
    const std::string html = read_text_file(out / "report" / "index.html");
    const auto by_type = rows_of(html, "detection-type");
    REQUIRE(by_type.size() == 2);
    CHECK(joined(by_type[0]) == cells({"internal", "imu_dropout", "1", "1", "100.0%", "50.0 ms",
                               "50.0 ms", "0.25 s", "100.0%"}));
    CHECK(joined(by_type[1]) == cells({"ext", "no fault monitors"}));
    const auto by_fam = rows_of(html, "detection-family");
    REQUIRE(by_fam.size() == 3);
    CHECK(joined(by_fam[1]) == cells({"internal", "all families", "1", "1", "1", "100.0%", "50.0 ms",
                              "50.0 ms", "0.25 s", "100.0%", "1", "0.10 s", "30.00 s", "2.00"}));
    CHECK(joined(by_fam[2]) == cells({"ext", "no fault monitors"}));
    // No resilience key: no off/on table, no summary key.
    CHECK(html.find("<table id='resilience'>") == std::string::npos);
    const Json s = load_json_file(out / "report" / "summary.json");
    CHECK(!s.contains("resilience"));
    REQUIRE(s["detection"]["estimators"].size() == 2);
    CHECK(s["detection"]["estimators"][1]["estimator"] == "ext");
    CHECK(s["detection"]["estimators"][1]["monitors"] == false);
    CHECK(s["detection"]["estimators"][1]["why"] == "no fault monitors");
  }
  {
    // A campaign from before the fault monitors: no run has a detection section.
    const fs::path out = d.path / "old";
    write_campaign(out,
                   {{"baseline", "baseline", "fault-free", "internal", "", 0, nullptr},
                    {"imu_dropout/1s", "imu_dropout", "1s", "internal", "", 0.2, nullptr}},
                   Json::parse(R"([{"name": "internal", "internal": true}])"), nullptr);
    REQUIRE_MESSAGE(report(out) == 0, read_text_file(out / "report.log"));
    const std::string html = read_text_file(out / "report" / "index.html");
    CHECK(html.find("<p id='detection-none'") != std::string::npos);
    CHECK(html.find("<table id='detection-type'>") == std::string::npos);
    CHECK(html.find("<table id='detection-family'>") == std::string::npos);
    const Json s = load_json_file(out / "report" / "summary.json");
    CHECK(s["detection"]["by_type"].empty());
    CHECK(s["detection"]["by_family"].empty());
    CHECK(s["detection"]["estimators"][0]["why"] == "no detection section");
  }
}
