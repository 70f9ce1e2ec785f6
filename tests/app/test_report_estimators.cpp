// The campaign report with several estimators: a tiny campaign runs every fault plan on the
// internal MSCKF and on an estimator whose command exits 3 at once, then `vifault report`
// must show both side by side: one column group per estimator in the results table with the
// numbers of results.csv, the crashed runs in the status table with the runner's detail, the
// paper's findings with one column per estimator (the verdicts recomputed here from
// results.csv), the campaign's initialization and frontend, and summary.json rows that name
// their estimator.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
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

int sh(const std::string& cmd) { return test::shell_status(cmd); }
std::string exe() { return VIFAULT_EXE; }

// The same shape as the campaign of test_campaign.cpp (8 s simulated sequence, simulated
// feature tracks, truth initialization), with families named as the paper's so that two of
// its findings can be checked: a camera blackout, random camera drops over two seeds, an IMU
// dropout.
std::string two_estimator_campaign(const fs::path& crash_file) {
  return R"({
  "name": "two_estimators",
  "sequence": {"simulate": {"duration_s": 8}},
  "frontend": "simulated",
  "init": "truth",
  "seeds": [1, 2],
  "estimators": ["internal", ")" +
         crash_file.string() + R"("],
  "families": [
    {"family": "duration_camera_drop", "runs": [
      {"label": "50 frames",
       "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 3}, "duration": {"frames": 50}}]}]},
    {"family": "random_camera_drop", "stochastic": true, "runs": [
      {"label": "p 0.10",
       "faults": [{"id": "r", "type": "camera_random_drop", "start": {"frame": 0}, "duration": "end", "probability": 0.1}]}]},
    {"family": "duration_imu_dropout", "runs": [
      {"label": "100 samples",
       "faults": [{"id": "d", "type": "imu_dropout", "start": {"time_s": 3}, "duration": {"samples": 100}}]}]}
  ]
})";
}

// How the report prints a length, a fraction and a time (scripts/report.py fmt_m, fmt_frac,
// fmt_s).
std::string length(double v) { return report_length(v); }
std::string percent(double v) {
  if (std::isnan(v)) return kDash;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100 * v);
  return buf;
}
std::string seconds(double v) {
  if (std::isnan(v)) return kDash;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", v);
  return buf;
}


struct Table {
  std::vector<std::string> header;             // the <th> cells, in order, over all header rows
  std::vector<std::vector<std::string>> rows;  // the <td> cells of each body row
};

// The first table after `marker`: header cells and body rows, cells unescaped, tags kept.
Table table_after(const std::string& html, const std::string& marker) {
  const auto start = html.find(marker);
  REQUIRE_MESSAGE(start != std::string::npos, "the page has no " << marker);
  const auto t0 = html.find("<table", start);
  REQUIRE(t0 != std::string::npos);
  const auto t1 = html.find("</table>", t0);
  REQUIRE(t1 != std::string::npos);
  const std::string table = html.substr(t0, t1 - t0);
  Table out;
  auto cells = [](const std::string& row, const std::string& tag) {
    std::vector<std::string> got;
    const std::string open = "<" + tag, close = "</" + tag + ">";
    for (auto p = row.find(open); p != std::string::npos; p = row.find(open, p + 1)) {
      const auto open_end = row.find('>', p) + 1;
      got.push_back(html_unescape(row.substr(open_end, row.find(close, open_end) - open_end)));
    }
    return got;
  };
  for (auto tr = table.find("<tr>"); tr != std::string::npos; tr = table.find("<tr>", tr + 1)) {
    const std::string row = table.substr(tr, table.find("</tr>", tr) - tr);
    const auto th = cells(row, "th");
    out.header.insert(out.header.end(), th.begin(), th.end());
    const auto td = cells(row, "td");
    if (!td.empty()) out.rows.push_back(td);
  }
  return out;
}

std::string joined(const std::vector<std::string>& cells) {
  std::string s;
  for (const auto& c : cells) s += c + " | ";
  return s;
}

// The rows of one estimator, family and label (over seeds).
std::vector<CsvRow> select(const std::vector<CsvRow>& rows, const std::string& est,
                           const std::string& fam, const std::string& label = "") {
  std::vector<CsvRow> out;
  for (const auto& r : rows)
    if (r.at("estimator") == est && r.at("family") == fam &&
        (label.empty() || r.at("label") == label))
      out.push_back(r);
  return out;
}

std::vector<double> column(const std::vector<CsvRow>& rows, const std::string& key) {
  std::vector<double> v;
  for (const auto& r : rows) v.push_back(csv_number(r.at(key)));
  return v;
}

// An estimator's four cells for one run label: ATE against its own baseline (median, and the
// min-max spread over seeds when there are several and a number), how the seeds ended,
// median pose coverage, median time to the first pose.
std::vector<std::string> estimator_cells(const std::vector<CsvRow>& rr) {
  const auto ate = column(rr, "ate_vs_baseline_m");
  std::string ate_cell = length(median(ate));
  if (rr.size() > 1 && !std::isnan(median(ate))) {
    std::vector<double> fin;
    for (double v : ate)
      if (!std::isnan(v)) fin.push_back(v);
    ate_cell += " (" + length(*std::min_element(fin.begin(), fin.end())) + kDash +
                length(*std::max_element(fin.begin(), fin.end())) + ")";
  }
  std::vector<std::string> order;
  std::map<std::string, int> count;
  for (const auto& r : rr) {
    const std::string s = r.at("status");
    if (!count[s]++) order.push_back(s);
  }
  std::string status;
  for (const auto& s : order) {
    if (s == "ok") continue;
    if (!status.empty()) status += ", ";
    status +=
        rr.size() == 1 ? s : std::to_string(count[s]) + "/" + std::to_string(rr.size()) + " " + s;
  }
  if (status.empty()) status = "ok";
  return {ate_cell, status, percent(median(column(rr, "pose_coverage"))),
          seconds(median(column(rr, "first_pose_s")))};
}

}  // namespace

TEST_CASE(
    "slow: the report puts estimators side by side: a column group each, the runs that did "
    "not end ok, the findings per estimator") {
  test::TempDir d("report_est");
  const fs::path crash = d.path / "crash.json";
  write_text_file(crash, R"({"name": "crash", "command": ["/bin/sh", "-c", "exit 3"],
 "trajectory": "est.tum", "format": "tum", "timeout_s": 30})");
  const fs::path camp = d.path / "two.json";
  write_text_file(camp, two_estimator_campaign(crash));
  const fs::path out = d.path / "out";
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  REQUIRE_MESSAGE(sh(env + exe() + " campaign " + camp.string() + " --out " + out.string() +
                     " --jobs 2 >/dev/null 2>" + (d.path / "campaign.err").string()) == 0,
                  read_text_file(d.path / "campaign.err"));
  REQUIRE_MESSAGE(sh(exe() + " report " + out.string() + " >" + (d.path / "report.log").string() +
                     " 2>&1") == 0,
                  read_text_file(d.path / "report.log"));
  const auto rows = read_results_csv(out / "results.csv");
  // 2 estimators x (baseline, blackout, 2 seeds of random drops, IMU dropout).
  REQUIRE(rows.size() == 10);
  const std::vector<std::string> ests = {"internal", "crash"};
  for (const auto& r : rows) {
    INFO(r.at("id"));
    CHECK(r.at("id").rfind(r.at("estimator") + "/", 0) == 0);
    CHECK(r.at("status") == (r.at("estimator") == "internal" ? "ok" : "crashed"));
  }
  const std::string html = read_text_file(out / "report" / "index.html");

  // The campaign's initialization and frontend.
  CHECK(html.find("Initialization <b>truth</b>, frontend <b>simulated</b>") != std::string::npos);

  // 1. The results table: per family (the baseline first) and label, the seeds, then each
  // estimator's four cells, then the paper's ATE and RPE (none for these families).
  {
    const Table t = table_after(html, "<h2>Results beside the paper</h2>");
    std::vector<std::string> want_header = {"family", "run",       "seeds",    "internal",
                                            "crash",  "paper ATE", "paper RPE"};
    for (std::size_t i = 0; i < ests.size(); ++i)
      for (const char* c : {"ATE vs baseline", "status", "coverage", "first pose"})
        want_header.push_back(c);
    CHECK(joined(t.header) == joined(want_header));
    const std::vector<std::pair<std::string, std::string>> labels = {
        {"baseline", "fault-free"},
        {"duration_camera_drop", "50 frames"},
        {"random_camera_drop", "p 0.10"},
        {"duration_imu_dropout", "100 samples"}};
    REQUIRE(t.rows.size() == labels.size());
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const auto& [fam, lab] = labels[i];
      std::vector<std::string> want = {fam, lab};
      want.push_back(std::to_string(select(rows, "internal", fam, lab).size()));
      for (const auto& e : ests) {
        const auto rr = select(rows, e, fam, lab);
        REQUIRE(!rr.empty());
        for (const auto& c : estimator_cells(rr)) want.push_back(c);
      }
      want.push_back(kDash);
      want.push_back(kDash);
      CHECK(joined(t.rows[i]) == joined(want));
    }
    // The internal estimator has numbers, the crashed one none (and nothing is borrowed from
    // the other's baseline).
    CHECK(t.rows[2][3].find(" cm") != std::string::npos);
    CHECK(t.rows[2][7] == kDash);
    CHECK(t.rows[2][8] == "2/2 crashed");
  }

  // 2. Every run that did not end ok, with the runner's detail, and no other.
  {
    const Table t = table_after(html, "<h2>Runs that did not end ok</h2>");
    CHECK(joined(t.header) == joined({"estimator", "run", "status", "detail"}));
    std::vector<std::string> want;
    for (const auto& r : rows)
      if (r.at("status") != "ok")
        want.push_back(joined({r.at("estimator"), r.at("id"), r.at("status"), "exit status 3"}));
    std::vector<std::string> got;
    for (const auto& r : t.rows) got.push_back(joined(r));
    CHECK(want.size() == 5);
    CHECK(got == want);
  }

  // 3. The findings, one column per estimator. The two these families allow, recomputed from
  // results.csv: camera faults against IMU faults (median ATE over the camera families against
  // the IMU dropout: reproduced from a ratio of 100, partly above 3), the blackout against
  // random drops. The crashed estimator has no data for either.
  {
    const Json paper = load_json_file(fs::path(VIFAULT_SOURCE_DIR) / "data/paper/table1.json");
    const Table t = table_after(html, "<table id='findings'>");
    CHECK(joined(t.header) == joined({"finding", "internal", "crash"}));
    std::vector<double> cam =
        column(select(rows, "internal", "duration_camera_drop"), "ate_vs_baseline_m");
    for (double v : column(select(rows, "internal", "random_camera_drop"), "ate_vs_baseline_m"))
      cam.push_back(v);
    const double imu =
        median(column(select(rows, "internal", "duration_imu_dropout"), "ate_vs_baseline_m"));
    const double ratio = imu / std::max(median(cam), 1e-9);
    const std::string v0 = ratio >= 100 ? "reproduced" : (ratio > 3 ? "partly" : "not reproduced");
    const double blk = median(
        column(select(rows, "internal", "duration_camera_drop", "50 frames"), "ate_vs_baseline_m"));
    const double rnd = median(
        column(select(rows, "internal", "random_camera_drop", "p 0.10"), "ate_vs_baseline_m"));
    REQUIRE(std::isfinite(ratio));
    REQUIRE(std::isfinite(blk));
    REQUIRE(std::isfinite(rnd));
    const std::string v2 = blk > rnd ? "reproduced" : "not reproduced";
    REQUIRE(t.rows.size() == 2);
    auto verdict = [](const std::string& cell) { return cell.substr(0, cell.find("<div")); };
    CHECK(t.rows[0][0] == paper["findings"][0].get<std::string>());
    CHECK(verdict(t.rows[0][1]) == v0);
    CHECK(t.rows[0][2] == "no data");
    CHECK(t.rows[1][0] == paper["findings"][2].get<std::string>());
    CHECK(verdict(t.rows[1][1]) == v2);
    CHECK(t.rows[1][1].find(length(blk) + " vs 10% random drop") != std::string::npos);
    CHECK(t.rows[1][2] == "no data");
  }

  // 4. summary.json: a row per estimator and run label naming its estimator, each estimator's
  // median against its own baseline (results.json's doubles), the findings naming theirs.
  {
    const Json s = load_json_file(out / "report" / "summary.json");
    const Json res = load_json_file(out / "results.json");
    CHECK(s["estimators"] == Json::array({"internal", "crash"}));
    CHECK(s["init"] == "truth");
    CHECK(s["frontend"] == "simulated");
    REQUIRE(s["families"].size() == 6);  // 2 estimators x 3 faulted labels
    for (const auto& row : s["families"]) {
      INFO(row.dump());
      std::vector<double> v;
      for (const auto& r : res["runs"])
        if (r["estimator"] == row["estimator"] && r["family"] == row["family"] &&
            r["label"] == row["label"])
          v.push_back(r["ate_vs_baseline_m"].is_number() ? r["ate_vs_baseline_m"].get<double>()
                                                         : std::nan(""));
      REQUIRE(!v.empty());
      const double m = median(v);
      if (row["estimator"] == "internal") {
        REQUIRE(row["ate_vs_baseline_m"].is_number());
        CHECK(row["ate_vs_baseline_m"].get<double>() == m);
        CHECK(row["status"] == "ok");
      } else {
        CHECK(row["estimator"] == "crash");
        CHECK(row["ate_vs_baseline_m"].is_null());
        CHECK(std::isnan(m));
        CHECK(row["status"].get<std::string>().find("crashed") != std::string::npos);
      }
    }
    REQUIRE(s["findings"].size() == 2);
    for (const auto& f : s["findings"]) CHECK(f["estimator"] == "internal");
  }

  // 5. Figures: the per-family panels say that the crashed estimator gave no poses; every
  // figure is on the page.
  CHECK(html.find("No poses from crash") != std::string::npos);
  std::size_t n_img = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1))
    ++n_img;
  CHECK(n_img == 3 * 2 + 2);  // trajectory and error per family, ATE and RPE bars
}
