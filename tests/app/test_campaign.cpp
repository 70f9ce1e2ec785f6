// End-to-end campaign tests: the values in results.csv and results.json (each row is what
// `vifault eval` gives on that run, the baseline is as accurate as measured, a longer camera
// drop peaks higher, the report's table holds the same numbers), a byte-identical rerun, resume
// after a kill, the report in headless Chromium, and campaign file validation. Sharding through
// GNU parallel and a Slurm array: test_scaleout.cpp.
#include <doctest/doctest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "results_util.hpp"
#include "test_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;
using namespace vifault::test;

namespace {

int sh(const std::string& cmd) { return test::shell_status(cmd); }

// A small campaign: 8 s sequence, simulated feature tracks, a few fault kinds.
std::string small_campaign(const fs::path& cache) {
  (void)cache;
  return R"({
  "name": "test_small",
  "sequence": {"simulate": {"duration_s": 8}},
  "frontend": "simulated",
  "init": "truth",
  "seeds": [1, 2],
  "families": [
    {"family": "camera_drop", "runs": [
      {"label": "10 frames", "params": {"frames": 10},
       "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4}, "duration": {"frames": 10}}]},
      {"label": "50 frames", "params": {"frames": 50},
       "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4}, "duration": {"frames": 50}}]}]},
    {"family": "imu_noise", "stochastic": true, "runs": [
      {"label": "5x", "params": {"factor": 5},
       "faults": [{"id": "n", "type": "imu_noise", "start": {"time_s": 4}, "duration": {"samples": 200}, "factor": 5}]}]},
    {"family": "imu_dropout", "runs": [
      {"label": "0.5 s", "params": {"samples": 100},
       "faults": [{"id": "d", "type": "imu_dropout", "start": {"time_s": 4}, "duration": {"samples": 100}}]}]}
  ]
})";
}

std::string exe() { return VIFAULT_EXE; }

// A number as results.csv prints it (6 significant digits; empty when not a number).
std::string printed(const Json& v) {
  if (!v.is_number()) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
  return buf;
}

double number(const Json& j, const std::string& ptr) {
  const Json::json_pointer p(ptr);
  return j.contains(p) && j.at(p).is_number() ? j.at(p).get<double>() : std::nan("");
}

// The columns of results.csv and where `vifault eval` puts each (docs/campaigns.md), for the
// campaign's metric settings (align se3, rpe_delta 1s). Against the truth, `vifault run --eval`
// scored the poses in memory while `vifault eval` reads estimate.tum, which holds them to 9
// decimals: positions within 0.5 nm, quaternion components within 5e-10, so each rotation within
// 2e-9 rad, and the alignment fitted to the rounded positions turns by a few 1e-9 rad more. The
// tolerance is what that rounding can move each metric by: lengths 1e-8 m (the alignment's turn
// times a lever arm of a few metres), rates 2e-8 m/s (a regression slope over 2 s windows weighs
// an error change by at most 1.5/s), angles 1e-6 deg (about 5e-9 rad doubled); counts, times on
// the frame grid and flags are exact. Measured over the 6 runs: at most 4.9e-10 m, 1.3e-10 m/s
// and 2.9e-7 deg apart.
struct Column {
  std::string name, pointer;
  double tolerance;
};
const std::vector<Column> kTruthColumns = {{"ate_m", "/ate/se3/translation_m/mean", 1e-8},
                                           {"ate_rmse_m", "/ate/se3/translation_m/rmse", 1e-8},
                                           {"ate_rot_deg", "/ate/se3/rotation_deg/mean", 1e-6},
                                           {"rpe_m", "/rpe/1s/translation_m/mean", 1e-8},
                                           {"rpe_rot_deg", "/rpe/1s/rotation_deg/mean", 1e-6},
                                           {"growth_mean_m_s", "/growth/rate_mean_m_per_s", 2e-8},
                                           {"growth_peak_m_s", "/growth/rate_peak_m_per_s", 2e-8},
                                           {"final_error_m", "/growth/final_error_m", 1e-8},
                                           {"recovery_s", "/fault_windows/0/time_to_recover_s", 0},
                                           {"coverage", "/association/coverage", 0}};
// Against the baseline run the campaign itself runs `vifault eval` on the written estimates:
// exact.
const std::vector<Column> kBaselineColumns = {
    {"ate_vs_baseline_m", "/ate/se3/translation_m/mean", 0},
    {"rpe_vs_baseline_m", "/rpe/1s/translation_m/mean", 0}};

// Half a unit in the last of the 6 significant digits results.csv prints.
double half_last_digit(double v) {
  if (v == 0 || !std::isfinite(v)) return 0;
  return 0.5 * std::pow(10.0, std::floor(std::log10(std::fabs(v))) - 5);
}

// The cells of the report's results table ("Results beside the paper"), one row per run label.
std::vector<std::vector<std::string>> report_table(const std::string& html) {
  const auto start = html.find("<h2>Results beside the paper</h2>");
  REQUIRE(start != std::string::npos);
  const auto end = html.find("</table>", start);
  REQUIRE(end != std::string::npos);
  const std::string table = html.substr(start, end - start);
  std::vector<std::vector<std::string>> rows;
  for (auto tr = table.find("<tr>"); tr != std::string::npos; tr = table.find("<tr>", tr + 1)) {
    const auto tr_end = table.find("</tr>", tr);
    const std::string row = table.substr(tr, tr_end - tr);
    std::vector<std::string> cells;
    for (auto td = row.find("<td"); td != std::string::npos; td = row.find("<td", td + 1)) {
      const auto open_end = row.find('>', td) + 1;
      cells.push_back(html_unescape(row.substr(open_end, row.find("</td>", open_end) - open_end)));
    }
    if (!cells.empty()) rows.push_back(cells);  // the header row has <th> cells only
  }
  return rows;
}

// The table the report must show for these results.csv rows: per family (the baseline first,
// then in order of appearance) and label, the median over seeds and the min-max spread.
std::vector<std::vector<std::string>> expected_report_table(
    const std::vector<std::map<std::string, std::string>>& rows) {
  std::vector<std::string> families = {"baseline"};
  for (const auto& r : rows)
    if (std::find(families.begin(), families.end(), r.at("family")) == families.end())
      families.push_back(r.at("family"));
  std::vector<std::vector<std::string>> table;
  for (const auto& fam : families) {
    std::vector<std::string> labels;
    for (const auto& r : rows)
      if (r.at("family") == fam &&
          std::find(labels.begin(), labels.end(), r.at("label")) == labels.end())
        labels.push_back(r.at("label"));
    for (const auto& lab : labels) {
      std::vector<double> ate_b, rpe_b, ate;
      int diverged = 0;
      for (const auto& r : rows) {
        if (r.at("family") != fam || r.at("label") != lab) continue;
        ate_b.push_back(csv_number(r.at("ate_vs_baseline_m")));
        rpe_b.push_back(csv_number(r.at("rpe_vs_baseline_m")));
        ate.push_back(csv_number(r.at("ate_m")));
        diverged += r.at("diverged") == "true";
      }
      const std::size_t n = ate.size();
      std::string ate_cell = report_length(median(ate_b));
      if (n > 1)
        ate_cell += " (" + report_length(*std::min_element(ate_b.begin(), ate_b.end())) + kDash +
                    report_length(*std::max_element(ate_b.begin(), ate_b.end())) + ")";
      table.push_back({fam, lab, std::to_string(n), ate_cell, report_length(median(rpe_b)),
                       report_length(median(ate)), kDash, kDash,
                       std::to_string(diverged) + "/" + std::to_string(n)});
    }
  }
  return table;
}

}  // namespace

TEST_CASE("campaign file validation names the key") {
  test::TempDir d;
  auto bad = [&](const std::string& text, const std::string& expect) {
    write_text_file(d.path / "c.json", text);
    try {
      app::load_campaign(d.path / "c.json");
      FAIL("accepted: " << text);
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(expect) != std::string::npos, e.what());
    }
  };
  bad(R"({"families": []})", "'name'");
  bad(R"({"name": "x", "famlies": []})", "families");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"label": "r", "faults": []}]}], "typo": 1})",
      "'typo'");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"faults": []}]}]})", "label");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"label": "r", "faults": []}, {"label": "r", "faults": []}]}]})",
      "duplicate");
  bad(R"({"name": "x", "frontend": "pixels", "families": []})", "frontend");
  bad(R"({"name": "x", "seeds": [-1], "families": []})", "seeds");
  CHECK(sh(exe() + " campaign " + (d.path / "c.json").string() + " --out " +
           (d.path / "o").string() + " 2>/dev/null") == 2);
  CHECK_FALSE(fs::exists(d.path / "o" / "results.csv"));
}

TEST_CASE("the shipped campaigns parse and hold every family of the paper's Table 1") {
  const fs::path src = VIFAULT_SOURCE_DIR;
  const auto spec = app::load_campaign(src / "campaigns/paper_table1.json");
  std::set<std::string> paper_families;
  for (const auto& r : spec.runs)
    if (r.params.contains("paper_family")) paper_families.insert(r.params["paper_family"]);
  for (const char* f :
       {"timing_camera_drop", "timing_imu_noise", "duration_camera_drop", "duration_imu_dropout",
        "random_camera_drop", "severity_imu_noise", "imu_bias_drift", "camera_noise", "combined"})
    CHECK_MESSAGE(paper_families.count(f), f);
  std::set<std::string> types;
  for (const auto& r : spec.runs)
    for (const auto& f : r.plan["faults"]) types.insert(f["type"].get<std::string>());
  CHECK(types.count("imu_noise"));
  CHECK(types.count("imu_scale"));
  CHECK(spec.runs.front().family == "baseline");
  CHECK_NOTHROW(app::load_campaign(src / "campaigns/quick.json"));
  for (const char* f : {"paper_table1_tracks.json", "demo_video.json"})
    CHECK_NOTHROW(app::load_campaign(src / "campaigns" / f));

  // all_faults.json: every fault type at x1 and x2, plans validated as the runner does.
  const auto all = app::load_campaign(src / "campaigns/all_faults.json");
  std::set<std::string> all_types;
  for (const auto& r : all.runs)
    for (const auto& f : r.plan["faults"]) all_types.insert(f["type"].get<std::string>());
  CHECK(all_types.size() == 20);
  CHECK(all.runs.size() == 1 + 2 * 20);
}

TEST_CASE(
    "slow: campaign results are what vifault eval gives; a rerun and a resume after a kill "
    "reproduce them") {
  test::TempDir d("camp");
  const fs::path camp = d.path / "small.json";
  write_text_file(camp, small_campaign(d.path / "cache"));
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";

  // 1. Plain run.
  const fs::path a = d.path / "a";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + a.string() +
             " --jobs 2 >/dev/null 2>" + (d.path / "a.err").string()) == 0);
  REQUIRE(fs::exists(a / "results.csv"));
  const std::string results_a = read_text_file(a / "results.csv");
  // 1 baseline + 2 camera_drop + 2 seeds of imu_noise + 1 dropout = 6 runs (+ header).
  CHECK(std::count(results_a.begin(), results_a.end(), '\n') == 7);

  // 1a. Every row is what `vifault eval` gives on that run's folder with the campaign's metric
  // settings: against the ground truth of the sequence, with the run's fault event log, and
  // against the baseline's estimate (association tolerance half the 20 Hz frame spacing, as the
  // campaign scores). results.json holds the same doubles, results.csv prints them to 6 digits.
  const auto spec = app::load_campaign(camp);
  const auto rows = read_results_csv(a / "results.csv");
  const Json res = load_json_file(a / "results.json");
  REQUIRE(rows.size() == spec.runs.size());
  REQUIRE(res["runs"].size() == spec.runs.size());
  std::string seq = read_text_file(a / "sequence.txt");
  seq.erase(std::remove(seq.begin(), seq.end(), '\n'), seq.end());
  const fs::path gt = fs::path(seq) / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const fs::path base_est = a / "runs" / "baseline" / "estimate.tum";
  std::map<std::string, Json> vs_truth;
  for (std::size_t i = 0; i < spec.runs.size(); ++i) {
    const auto& run = spec.runs[i];
    const auto& row = rows[i];
    const Json& jrow = res["runs"][i];
    INFO("run " << run.id);
    REQUIRE(row.at("id") == run.id);
    REQUIRE(jrow.at("id") == run.id);
    const fs::path dir = a / "runs" / app::run_dir_name(run);
    const fs::path est = dir / "estimate.tum";
    const fs::path m_truth = d.path / "eval" / (app::run_dir_name(run) + ".truth.json");
    const fs::path m_base = d.path / "eval" / (app::run_dir_name(run) + ".baseline.json");
    fs::create_directories(m_truth.parent_path());
    std::string faults;
    if (fs::exists(dir / "fault_events.csv"))
      faults = " --faults " + (dir / "fault_events.csv").string();
    REQUIRE(sh(exe() + " eval --est " + est.string() + " --ref " + gt.string() +
               " --align se3 --rpe-delta 1s" + faults + " --out " + m_truth.string() +
               " >/dev/null 2>&1") == 0);
    REQUIRE(sh(exe() + " eval --est " + est.string() + " --ref " + base_est.string() +
               " --align se3 --rpe-delta 1s --max-dt 0.025 --out " + m_base.string() +
               " >/dev/null 2>&1") == 0);
    const Json e_truth = load_json_file(m_truth);
    const Json e_base = load_json_file(m_base);
    vs_truth[run.id] = e_truth;
    auto check_column = [&](const Column& col, const Json& eval) {
      const Json::json_pointer p(col.pointer);
      const Json v = eval.contains(p) ? eval.at(p) : Json();
      INFO("column " << col.name << " (eval " << col.pointer << " = " << v.dump() << ")");
      if (!v.is_number() || col.tolerance == 0) {
        CHECK(row.at(col.name) == printed(v));
        CHECK(jrow.at(col.name) == (v.is_number() ? v : Json()));
        return;
      }
      REQUIRE(jrow.at(col.name).is_number());
      REQUIRE_FALSE(row.at(col.name).empty());
      const double want = v.get<double>();
      CHECK(std::fabs(jrow.at(col.name).get<double>() - want) <= col.tolerance);
      const double shown = std::stod(row.at(col.name));
      CHECK(std::fabs(shown - want) <= half_last_digit(shown) + col.tolerance);
      // results.csv prints results.json's number.
      CHECK(row.at(col.name) == printed(jrow.at(col.name)));
    };
    for (const auto& col : kTruthColumns) check_column(col, e_truth);
    for (const auto& col : kBaselineColumns) check_column(col, e_base);
    // What `vifault run --eval` wrote into the run's folder is what results.json holds.
    const Json m_run = load_json_file(dir / "metrics.json");
    for (const auto& col : kTruthColumns) {
      const Json::json_pointer p(col.pointer);
      CHECK_MESSAGE(jrow.at(col.name) ==
                        (m_run.contains(p) && m_run.at(p).is_number() ? m_run.at(p) : Json()),
                    col.name);
    }
    const bool diverged = e_truth["divergence"]["diverged"].get<bool>();
    CHECK(row.at("diverged") == (diverged ? "true" : "false"));
    CHECK(jrow.at("diverged") == diverged);
    CHECK(row.at("family") == run.family);
    CHECK(row.at("label") == run.label);
    CHECK(row.at("seed") == std::to_string(run.seed));
    CHECK(Json::parse(row.at("params")) == run.params);
  }

  // 1b. The fault-free baseline: finite and as accurate as measured. Measured: ATE 2.34 mm
  // (8 s, simulated tracks, truth init); a broken filter or alignment is off by far more than
  // the band, whose lower edge catches an estimate scored against itself.
  const double base_ate_m = csv_number(rows[0].at("ate_m"));
  CHECK(rows[0].at("id") == "baseline");
  CHECK(std::isfinite(base_ate_m));
  CHECK(base_ate_m > 0.0012);
  CHECK(base_ate_m < 0.0035);
  CHECK(rows[0].at("diverged") == "false");
  CHECK(csv_number(rows[0].at("ate_vs_baseline_m")) < 1e-9);  // the baseline against itself

  // 1c. A longer camera drop peaks higher: the VIO dead-reckons on the IMU alone through the
  // blackout, and the first 10 frames of both drops are the same. Measured peak error in the
  // fault window: 3.7 mm for 10 frames, 27.6 mm for 50 frames, the latter at the end of the
  // blackout (6.5 s; the drop covers 4.0-6.45 s).
  {
    const Json& d10 = vs_truth.at("camera_drop/10 frames");
    const Json& d50 = vs_truth.at("camera_drop/50 frames");
    const double peak10_m = number(d10, "/fault_windows/0/peak_m");
    const double peak50_m = number(d50, "/fault_windows/0/peak_m");
    CHECK(number(d50, "/fault_windows/0/t1_s") - number(d50, "/fault_windows/0/t0_s") ==
          doctest::Approx(2.45));
    CHECK(std::isfinite(peak10_m));
    CHECK(peak50_m >= peak10_m);
    const double peak50_t_s = number(d50, "/fault_windows/0/peak_t_s");
    CHECK(peak50_t_s >= 4.0);
    CHECK(peak50_t_s <= 6.45 + 0.5);
  }

  // 1d. The report's table holds the numbers of results.csv (median over seeds, spread,
  // diverged count), as the page prints them.
  REQUIRE(sh(exe() + " report " + a.string() + " >" + (d.path / "report.log").string() + " 2>&1") ==
          0);
  const auto shown = report_table(read_text_file(a / "report" / "index.html"));
  const auto expected = expected_report_table(rows);
  CHECK(shown.size() == 5);  // baseline, 2 camera drops, imu_noise (2 seeds), imu_dropout
  REQUIRE(shown.size() == expected.size());
  for (std::size_t i = 0; i < shown.size(); ++i) {
    std::string got, want;
    for (const auto& c : shown[i]) got += c + " | ";
    for (const auto& c : expected[i]) want += c + " | ";
    CHECK(got == want);
  }

  // 2. Rerun from scratch reproduces results.csv byte for byte.
  const fs::path b = d.path / "b";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + b.string() +
             " --jobs 1 >/dev/null 2>&1") == 0);
  CHECK(read_text_file(b / "results.csv") == results_a);

  // 3. Kill midway, then resume: same results.
  const fs::path c = d.path / "c";
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string out = c.string();
    const std::string cache = "VIFAULT_CACHE=" + (d.path / "cache").string();
    putenv(const_cast<char*>(cache.c_str()));
    execl(VIFAULT_EXE, VIFAULT_EXE, "campaign", camp.c_str(), "--out", out.c_str(), "--jobs", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until at least one run is complete, then interrupt.
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (fs::exists(c / "runs" / "baseline" / "metrics.json")) break;
  }
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  CHECK_FALSE(fs::exists(c / "results.csv"));
  for (const auto& e : fs::directory_iterator(c / "runs"))
    CHECK_MESSAGE(fs::exists(e.path() / "metrics.json"),
                  "incomplete run folder left: " << e.path());
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + c.string() +
             " --jobs 2 >/dev/null 2>&1") == 0);
  CHECK(read_text_file(c / "results.csv") == results_a);
}

namespace {
// The headless browser the report test uses: chromium-headless-shell (Debian) or chromium.
std::string find_chromium() {
  for (const char* c : {"chromium-headless-shell", "chromium", "chromium-browser"})
    if (sh(std::string("command -v ") + c + " >/dev/null 2>&1") == 0) return c;
  return {};
}
}  // namespace

TEST_CASE("slow: the report page renders in headless Chromium and every figure loads") {
  const std::string browser = find_chromium();
  if (browser.empty())
    VIFAULT_SKIP("no headless Chromium (scripts/install_deps.sh installs chromium-headless-shell)");
  test::TempDir d("report");
  const fs::path camp = d.path / "small.json";
  write_text_file(camp, small_campaign(d.path / "cache"));
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  const fs::path out = d.path / "c";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + out.string() +
             " --jobs 2 >/dev/null 2>&1") == 0);
  REQUIRE(sh(exe() + " report " + out.string() + " >" + (d.path / "report.log").string() +
             " 2>&1") == 0);
  const fs::path page = out / "report" / "index.html";
  REQUIRE(fs::exists(page));
  const std::string html = read_text_file(page);
  std::size_t n_img = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1))
    ++n_img;
  REQUIRE(n_img >= 4);  // trajectories, error over time, ATE and RPE bars at least
  // Every figure is also written as PNG and PDF.
  std::size_t n_png = 0, n_pdf = 0;
  for (const auto& e : fs::directory_iterator(out / "report")) {
    n_png += e.path().extension() == ".png";
    n_pdf += e.path().extension() == ".pdf";
  }
  CHECK(n_png == n_img);
  CHECK(n_pdf == n_img);

  // The browser runs the page's own check after the load event and writes the count into the DOM.
  const fs::path dom = d.path / "dom.html";
  const std::string cmd = browser +
                          " --headless --no-sandbox --disable-gpu --virtual-time-budget=20000 "
                          "--user-data-dir=" +
                          (d.path / "profile").string() + " --dump-dom file://" + page.string() +
                          " >" + dom.string() + " 2>" + (d.path / "chromium.log").string();
  REQUIRE_MESSAGE(sh(cmd) == 0, read_text_file(d.path / "chromium.log"));
  const std::string rendered = read_text_file(dom);
  const std::string expect =
      "figures loaded: " + std::to_string(n_img) + " of " + std::to_string(n_img);
  CHECK_MESSAGE(rendered.find(expect) != std::string::npos,
                "expected \"" << expect << "\" in the rendered page; got: "
                              << rendered.substr(
                                     std::min(rendered.size(), rendered.find("image-check")), 120));
}
