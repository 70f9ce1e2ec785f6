// The campaign key `resilience` (docs/campaigns.md): every run once per value of our filter's
// fault mitigation (`vifault run --resilience`), each value scored against its own baseline;
// ids, the child's arguments, the results column and strict parsing.
#include <doctest/doctest.h>

#include <map>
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

namespace {

const std::string kExe = VIFAULT_EXE;

int sh(const std::string& cmd) { return test::shell_status(cmd); }

// An 8 s sequence on simulated feature tracks with one IMU gain burst: x5 for 200 samples
// (1 s) from t = 4 s.
Json burst_campaign() {
  return Json::parse(R"({
  "name": "resilience_burst",
  "sequence": {"simulate": {"duration_s": 8}},
  "frontend": "simulated",
  "init": "truth",
  "families": [
    {"family": "imu_scale", "runs": [
      {"label": "5x", "params": {"factor": 5},
       "faults": [{"id": "x5", "type": "imu_scale", "start": {"time_s": 4}, "duration": {"samples": 200}, "factor": 5}]}]}
  ]
})");
}

std::vector<std::string> ids(const app::CampaignSpec& spec) {
  std::vector<std::string> v;
  for (const auto& r : spec.runs) v.push_back(r.id);
  return v;
}

}  // namespace

TEST_CASE("campaign key resilience: one pass per value, ids and baselines per value") {
  test::TempDir d("res_spec");
  // Without the key: one pass with the run default, the ids as always.
  const app::CampaignSpec plain = app::parse_campaign(burst_campaign(), "c.json", d.path);
  CHECK(ids(plain) == std::vector<std::string>{"baseline", "imu_scale/5x"});
  CHECK(plain.resilience.empty());
  for (const auto& r : plain.runs) CHECK(r.resilience.empty());
  CHECK(app::baseline_id(plain, plain.runs.back()) == "baseline");

  Json j = burst_campaign();
  j["resilience"] = {"off", "on"};
  const app::CampaignSpec spec = app::parse_campaign(j, "c.json", d.path);
  CHECK(spec.resilience == std::vector<std::string>{"off", "on"});
  CHECK(ids(spec) == std::vector<std::string>{"resilience-off/baseline",
                                              "resilience-off/imu_scale/5x",
                                              "resilience-on/baseline",
                                              "resilience-on/imu_scale/5x"});
  for (const auto& r : spec.runs) {
    CAPTURE(r.id);
    CHECK(r.id.rfind("resilience-" + r.resilience + "/", 0) == 0);
    CHECK(app::baseline_id(spec, r) == "resilience-" + r.resilience + "/baseline");
  }
  CHECK(spec.runs[0].family == "baseline");
  CHECK(spec.runs[2].family == "baseline");
  CHECK(app::run_dir_name(spec.runs[3]) == "resilience-on_imu_scale_5x");

  // One value alone; with `estimators` the estimator's name comes first.
  j["resilience"] = {"on"};
  j["estimators"] = {"internal"};
  const app::CampaignSpec one = app::parse_campaign(j, "c.json", d.path);
  CHECK(ids(one) == std::vector<std::string>{"internal/resilience-on/baseline",
                                             "internal/resilience-on/imu_scale/5x"});
  CHECK(app::baseline_id(one, one.runs.back()) == "internal/resilience-on/baseline");
}

TEST_CASE("campaign key resilience: anything but unique \"off\"/\"on\" strings is an error "
          "naming it") {
  test::TempDir d("res_bad");
  auto error_of = [&](const Json& value, const Json& estimators = Json()) {
    Json j = burst_campaign();
    j["resilience"] = value;
    if (!estimators.is_null()) j["estimators"] = estimators;
    try {
      app::parse_campaign(j, "c.json", d.path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  for (const Json& bad : {Json("on"), Json::array(), Json{"on", "on"}, Json{"off", "maybe"},
                          Json{1}, Json{"ON"}, Json::object(), Json(true),
                          // Nested array spelt out: a one-element brace list copies on some compilers.
                          Json::array({Json::array({"on"})})}) {
    CAPTURE(bad.dump());
    const std::string e = error_of(bad);
    CHECK_MESSAGE(e.find("c.json") != std::string::npos, e);
    CHECK_MESSAGE(e.find("resilience") != std::string::npos, e);
  }
  CHECK(error_of(Json{"on", "on"}).find("twice") != std::string::npos);
  // The mitigation is our filter's: an external estimator beside the key is refused, naming both.
  const std::string ext = error_of(Json{"off", "on"}, Json{"internal", "vifault"});
  CHECK_MESSAGE(ext.find("resilience") != std::string::npos, ext);
  CHECK_MESSAGE(ext.find("'vifault'") != std::string::npos, ext);
  CHECK_MESSAGE(ext.find("external") != std::string::npos, ext);
  CHECK(error_of(Json{"off", "on"}, Json{"internal"}) == "no error");
  // The command line: exit 2, the key named, nothing run.
  Json j = burst_campaign();
  j["resilience"] = {"off", "sometimes"};
  write_text_file(d.path / "c.json", j.dump(2));
  CHECK(sh(kExe + " campaign " + (d.path / "c.json").string() + " --out " +
           (d.path / "o").string() + " 2> " + (d.path / "err").string()) == 2);
  CHECK(read_text_file(d.path / "err").find("resilience") != std::string::npos);
  CHECK_FALSE(fs::exists(d.path / "o" / "results.csv"));
}

TEST_CASE("campaign with resilience off and on: both passes run, each against its own baseline; "
          "mitigation keeps an imu_scale x5 burst small") {
  test::TempDir d("res_camp");
  Json j = burst_campaign();
  j["resilience"] = {"off", "on"};
  write_text_file(d.path / "camp.json", j.dump(2));
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  REQUIRE(sh(env + kExe + " campaign " + (d.path / "camp.json").string() + " --out " +
             (d.path / "out").string() + " -j 2 > " + (d.path / "log").string() + " 2>&1") == 0);

  // Every child ran with its value (the run's config.json records what the filter ran with).
  for (const char* v : {"off", "on"}) {
    for (const char* run : {"baseline", "imu_scale_5x"}) {
      const fs::path dir = d.path / "out" / "runs" / ("resilience-" + std::string(v) + "_" + run);
      CAPTURE(dir);
      REQUIRE(fs::exists(dir / "metrics.json"));
      CHECK(load_json_file(dir / "config.json")["resilience"] == v);
    }
  }

  const auto rows = test::read_results_csv(d.path / "out" / "results.csv");
  REQUIRE(rows.size() == 4);
  std::map<std::string, test::CsvRow> by_id;
  for (const auto& r : rows) by_id[r.at("id")] = r;
  REQUIRE(by_id.size() == 4);
  const std::string header = read_text_file(d.path / "out" / "results.csv").substr(0, 400);
  CHECK(header.find(",estimator,resilience,status,") != std::string::npos);
  for (const char* v : {"off", "on"}) {
    const std::string p = "resilience-" + std::string(v) + "/";
    REQUIRE(by_id.count(p + "baseline"));
    REQUIRE(by_id.count(p + "imu_scale/5x"));
    const auto& b = by_id[p + "baseline"];
    const auto& r = by_id[p + "imu_scale/5x"];
    CHECK(b.at("resilience") == v);
    CHECK(r.at("resilience") == v);
    CHECK(b.at("family") == "baseline");
    CHECK(r.at("family") == "imu_scale");
    CHECK(b.at("estimator") == "internal");
    CHECK(b.at("status") == "ok");
    CHECK(r.at("status") == "ok");
    // Its own baseline: zero against itself.
    CHECK(test::csv_number(b.at("ate_vs_baseline_m")) < 1e-9);
    // The faulted run was scored against the baseline of its own value.
    const Json vs = load_json_file(d.path / "out" / "vs_baseline" /
                                   ("resilience-" + std::string(v) + "_imu_scale_5x.json"));
    CHECK(fs::path(vs["inputs"]["ref"].get<std::string>()).parent_path().filename() ==
          "resilience-" + std::string(v) + "_baseline");
  }
  const double off = test::csv_number(by_id["resilience-off/imu_scale/5x"].at("ate_vs_baseline_m"));
  const double on = test::csv_number(by_id["resilience-on/imu_scale/5x"].at("ate_vs_baseline_m"));
  MESSAGE("imu_scale x5, ATE against its baseline: mitigation off " << off << " m, on " << on
                                                                     << " m");
  CHECK(off > 0.5);     // without mitigation the burst gives metres of error
  CHECK(on < 0.5 * off);
  CHECK(on < 0.5);

  const Json res = load_json_file(d.path / "out" / "results.json");
  CHECK(res["resilience"] == Json{"off", "on"});
  REQUIRE(res["runs"].size() == 4);
  for (const auto& r : res["runs"]) {
    CAPTURE(r["id"]);
    const std::string v = r["resilience"].get<std::string>();
    CHECK(r["id"].get<std::string>().rfind("resilience-" + v + "/", 0) == 0);
  }
}

TEST_CASE("the shipped campaign paper_table1_tracks_resilience is paper_table1_tracks twice") {
  const fs::path src = VIFAULT_SOURCE_DIR;
  const app::CampaignSpec tracks = app::load_campaign(src / "campaigns/paper_table1_tracks.json");
  const app::CampaignSpec both =
      app::load_campaign(src / "campaigns/paper_table1_tracks_resilience.json");
  CHECK(tracks.resilience.empty());
  CHECK(both.resilience == std::vector<std::string>{"off", "on"});
  REQUIRE(both.runs.size() == 2 * tracks.runs.size());
  const std::size_t n = tracks.runs.size();
  for (std::size_t i = 0; i < n; ++i) {
    CAPTURE(tracks.runs[i].id);
    CHECK(both.runs[i].id == "resilience-off/" + tracks.runs[i].id);
    CHECK(both.runs[n + i].id == "resilience-on/" + tracks.runs[i].id);
    CHECK(both.runs[i].plan == tracks.runs[i].plan);
    CHECK(both.runs[n + i].plan == tracks.runs[i].plan);
  }
}
