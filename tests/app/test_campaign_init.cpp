// A family's own start (campaign key families[].init, docs/campaigns.md): its runs start so and
// are scored against a baseline started the same way; and the main job complete: every row of
// the shipped paper campaign that `make demo` runs has a number.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "results_util.hpp"
#include "test_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;
using vifault::test::read_results_csv;

namespace {

const std::string kExe = VIFAULT_EXE;

int sh(const std::string& cmd) { return test::shell_status(cmd); }

Json two_families() {
  return Json::parse(R"({
  "name": "family_init",
  "sequence": {"simulate": {"duration_s": 8}},
  "frontend": "simulated",
  "init": "static",
  "families": [
    {"family": "drift", "init": "truth", "runs": [
      {"label": "0.01", "faults": [{"id": "d", "type": "imu_bias_drift", "start": {"sample": 0},
                                    "duration": "end", "gyro_rate": 0.01}]}]},
    {"family": "drop", "runs": [
      {"label": "10", "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4},
                                  "duration": {"frames": 10}}]}]},
    {"family": "drop_static", "init": "static", "runs": [
      {"label": "10", "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4},
                                  "duration": {"frames": 10}}]}]}
  ]
})");
}

std::vector<std::string> ids(const app::CampaignSpec& spec) {
  std::vector<std::string> v;
  for (const auto& r : spec.runs) v.push_back(r.id);
  return v;
}

// The rows of results.csv that have no number: a status other than ok, or no ATE against the
// truth or the baseline.
std::vector<std::string> rows_without_numbers(const fs::path& results_csv) {
  std::vector<std::string> bad;
  for (const auto& row : read_results_csv(results_csv)) {
    const bool number = !row.at("ate_m").empty() && std::isfinite(std::stod(row.at("ate_m"))) &&
                        !row.at("ate_vs_baseline_m").empty();
    if (row.at("status") != "ok" || !number) bad.push_back(row.at("id") + " (" + row.at("status") + ")");
  }
  return bad;
}

}  // namespace

TEST_CASE("campaign family init: its runs start so, against a baseline started the same way") {
  test::TempDir d("fam_init");
  const app::CampaignSpec spec = app::parse_campaign(two_families(), "c.json", d.path);
  CHECK(spec.family_init);
  CHECK(ids(spec) == std::vector<std::string>{"baseline", "baseline-init-truth", "drift/0.01",
                                              "drop/10", "drop_static/10"});
  CHECK(spec.runs[1].family == "baseline");
  CHECK(spec.runs[1].init == "truth");
  CHECK(spec.runs[1].plan["faults"].empty());
  CHECK(spec.runs[2].init == "truth");
  // The campaign's own start (given or not) is no extra start.
  CHECK(spec.runs[3].init.empty());
  CHECK(spec.runs[4].init.empty());
  CHECK(app::baseline_id(spec, spec.runs[2]) == "baseline-init-truth");
  CHECK(app::baseline_id(spec, spec.runs[3]) == "baseline");
  CHECK(app::baseline_id(spec, spec.runs[4]) == "baseline");

  // Without the key: no extra baseline, no column (the tables keep their bytes).
  Json plain = two_families();
  for (auto& f : plain["families"]) f.erase("init");
  const app::CampaignSpec p = app::parse_campaign(plain, "c.json", d.path);
  CHECK_FALSE(p.family_init);
  CHECK(ids(p) == std::vector<std::string>{"baseline", "drift/0.01", "drop/10", "drop_static/10"});

  // An external estimator starts itself: its pass has no extra baseline and no family init.
  Json both = two_families();
  both["estimators"] = {"internal", "vifault"};
  const app::CampaignSpec b = app::parse_campaign(both, "c.json", d.path);
  CHECK(ids(b) == std::vector<std::string>{
                      "internal/baseline", "internal/baseline-init-truth", "internal/drift/0.01",
                      "internal/drop/10", "internal/drop_static/10", "vifault/baseline",
                      "vifault/drift/0.01", "vifault/drop/10", "vifault/drop_static/10"});
  CHECK(app::baseline_id(b, b.runs[2]) == "internal/baseline-init-truth");
  CHECK(b.runs[6].init.empty());
  CHECK(app::baseline_id(b, b.runs[6]) == "vifault/baseline");

  // Anything but a known start is an error naming the key.
  Json bad = two_families();
  bad["families"][0]["init"] = "fast";
  try {
    app::parse_campaign(bad, "c.json", d.path);
    FAIL("no error for init 'fast'");
  } catch (const InputError& e) {
    const std::string what = e.what();
    CHECK_MESSAGE(what.find("c.json") != std::string::npos, what);
    CHECK_MESSAGE(what.find("families[0].init") != std::string::npos, what);
  }
}

TEST_CASE(
    "slow: make demo's paper campaign has a number in every row; the bias drift rows start from "
    "the truth against a baseline started so") {
  test::TempDir d("main_job");
  const fs::path src = VIFAULT_SOURCE_DIR;
  const fs::path shipped = src / "campaigns/paper_table1_tracks.json";
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  const fs::path out = d.path / "paper";
  REQUIRE(sh(env + kExe + " campaign " + shipped.string() + " --out " + out.string() +
             " --jobs 2 >/dev/null 2>" + (d.path / "err").string()) == 0);
  const std::vector<std::string> bad = rows_without_numbers(out / "results.csv");
  CHECK_MESSAGE(bad.empty(), "rows without a number: " << bad.size() << ", first "
                                                         << (bad.empty() ? "" : bad.front()));

  // Which start each row used, and the drift rows scored against the truth-started baseline.
  const app::CampaignSpec spec = app::load_campaign(shipped);
  const auto rows = read_results_csv(out / "results.csv");
  const Json res = load_json_file(out / "results.json");
  REQUIRE(rows.size() == spec.runs.size());
  int drift_rows = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& run = spec.runs[i];
    CAPTURE(run.id);
    const bool drift = run.family == "imu_bias_drift";
    CHECK(rows[i].at("init") == (drift || run.id == "baseline-init-truth" ? "truth" : "static"));
    if (!drift) continue;
    ++drift_rows;
    const fs::path est = out / "runs" / app::run_dir_name(run) / "estimate.tum";
    double vs[2] = {0, 0};
    int k = 0;
    for (const char* base : {"baseline-init-truth", "baseline"}) {
      const fs::path m = d.path / (app::run_dir_name(run) + "." + base + ".json");
      REQUIRE(sh(kExe + " eval --est " + est.string() + " --ref " +
                 (out / "runs" / base / "estimate.tum").string() +
                 " --align se3 --rpe-delta 1s --max-dt 0.025 --out " + m.string() +
                 " >/dev/null 2>&1") == 0);
      vs[k++] = load_json_file(m).at(Json::json_pointer("/ate/se3/translation_m/mean")).get<double>();
    }
    const double got = res["runs"][i].at("ate_vs_baseline_m").get<double>();
    CHECK(got == doctest::Approx(vs[0]).epsilon(1e-9));
    CHECK(std::abs(got - vs[1]) > 1e-6 * std::abs(vs[1]));  // not the static baseline's
  }
  CHECK(drift_rows == 3);

  // The report says which start each row used.
  REQUIRE(sh(kExe + " report " + out.string() + " >/dev/null 2>&1") == 0);
  const std::string page = read_text_file(out / "report" / "index.html");
  CHECK(page.find("<th>start</th>") != std::string::npos);
  CHECK(page.find("<td>imu_bias_drift</td><td>rate 0.05</td><td>truth</td>") != std::string::npos);
  CHECK(page.find("<td>timing_camera_drop</td><td>start 5 s</td><td>static</td>") !=
        std::string::npos);

  // Control: the drift family started as the rest (at rest) gets no number, and the check
  // above says so.
  Json ctl = load_json_file(shipped);
  Json drift_family;
  for (const auto& f : ctl["families"])
    if (f["family"] == "imu_bias_drift") drift_family = f;
  drift_family.erase("init");
  ctl["name"] = "drift_at_rest";
  ctl["families"] = Json::array({drift_family});
  write_text_file(d.path / "ctl.json", ctl.dump(2));
  REQUIRE(sh(env + kExe + " campaign " + (d.path / "ctl.json").string() + " --out " +
             (d.path / "ctl").string() + " --jobs 2 >/dev/null 2>&1") == 0);
  CHECK(rows_without_numbers(d.path / "ctl" / "results.csv").size() >= 2);
}
