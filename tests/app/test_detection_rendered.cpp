// Fault detection and mitigation per fault type on one rendered sequence: every fault type of
// campaigns/all_faults.json at its example severity, its times scaled to a 20 s default walk
// (x 0.4; windows of more than 5 s cut to 5 s), image frontend, start from truth, mitigation on.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "test_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const std::string kExe = VIFAULT_EXE;

Json rendered_20s_campaign(const fs::path& all_faults) {
  Json c = load_json_file(all_faults);
  Json fams = Json::array();
  for (Json fam : c["families"]) {
    Json runs = Json::array();
    for (Json run : fam["runs"]) {
      if (run["label"] != "x1") continue;
      for (Json& f : run["faults"]) {
        Json& s = f["start"];
        if (s.contains("time_s")) s["time_s"] = 0.4 * s["time_s"].get<double>();
        for (const char* k : {"frame", "sample"})
          if (s.contains(k)) s[k] = std::lround(0.4 * s[k].get<double>());
        Json& d = f["duration"];
        if (d.is_object() && d.contains("time_s") && d["time_s"].get<double>() > 5) d["time_s"] = 5;
      }
      runs.push_back(run);
    }
    fam["runs"] = runs;
    fams.push_back(fam);
  }
  return Json{{"name", "detection_rendered"},
              {"sequence", {{"simulate", {{"duration_s", 20}}}}},
              {"frontend", "images"},
              {"init", "truth"},
              {"resilience", {"on"}},
              {"families", fams}};
}

}  // namespace

TEST_CASE("slow: detection and mitigation per fault type on a rendered 20 s sequence: recall 1, "
          "kind right but the IMU time offset's, false alarms as measured") {
  test::TempDir d("det_rendered");
  const fs::path src = VIFAULT_SOURCE_DIR;
  write_text_file(d.path / "c.json", rendered_20s_campaign(src / "campaigns/all_faults.json").dump(1));
  const fs::path out = d.path / "out";
  REQUIRE(test::shell_status("VIFAULT_CACHE=" + (d.path / "cache").string() + " " + kExe +
                             " campaign " + (d.path / "c.json").string() + " --out " +
                             out.string() + " --jobs 2 >/dev/null 2>" +
                             (d.path / "err").string()) == 0);
  // Measured false alarms (detections outside every fault window; fault-free time differs by
  // type): zero unless listed. The desync and the camera offset are judged through the
  // updates, which the fault disturbs beyond its window.
  const std::map<std::string, int> max_false_alarms = {
      {"camera_desync", 8}, {"camera_drop", 1}, {"camera_time_offset", 9}, {"imu_freeze", 1},
      {"imu_time_offset", 4}};
  // Mean ATE against the truth with mitigation on, measured x 1.25. The IMU gap and freeze in
  // the head turn at 10 s gave 42 m and 23 m while the tracker took the gyro rate held through
  // them as its rotation prior.
  const std::map<std::string, double> max_ate_m = {
      {"camera_blur", 0.0049}, {"camera_desync", 0.139}, {"camera_drop", 0.005},
      {"camera_exposure", 0.0042}, {"camera_freeze", 0.0037}, {"camera_jitter", 0.0058},
      {"camera_noise", 0.0048}, {"camera_occlusion", 0.0033}, {"camera_random_drop", 0.0052},
      {"camera_time_offset", 0.0635}, {"imu_bias_drift", 0.0379}, {"imu_bias_step", 0.026},
      {"imu_dropout", 0.0049}, {"imu_freeze", 0.0048}, {"imu_jitter", 0.0052}, {"imu_noise", 0.004}, {"imu_saturation", 0.006},
      {"imu_scale", 0.0682}, {"imu_spike", 0.004}, {"imu_time_offset", 0.0327}};
  const app::CampaignSpec spec = app::load_campaign(d.path / "c.json");
  int faulted = 0;
  for (const auto& run : spec.runs) {
    CAPTURE(run.id);
    const Json m = load_json_file(out / "runs" / app::run_dir_name(run) / "metrics.json");
    const double ate = m.at(Json::json_pointer("/ate/se3/translation_m/mean")).get<double>();
    if (run.family == "baseline") {
      // Fault-free: no detection in 20 s.
      const std::string det =
          read_text_file(out / "runs" / app::run_dir_name(run) / "detections.csv");
      CHECK(det.find(",onset,") == std::string::npos);
      CHECK(std::count(det.begin(), det.end(), '\n') == 3);  // header, start, end
      continue;
    }
    ++faulted;
    const Json& det = m.at("detection");
    const int fa = det["false_alarms"]["count"].get<int>();
    MESSAGE(run.family << ": recall " << det["overall"]["recall"] << ", kind "
                       << det["overall"]["kind_accuracy"] << ", false alarms " << fa
                       << ", ATE " << ate * 100 << " cm");
    CHECK(det["overall"]["recall"].get<double>() == 1.0);
    if (run.family == "imu_time_offset")
      CHECK(det["overall"]["kind_accuracy"].get<double>() == 0.0);  // which clock is off cannot be told
    else
      CHECK(det["overall"]["kind_accuracy"].get<double>() == 1.0);
    const auto f = max_false_alarms.find(run.family);
    CHECK(fa <= (f == max_false_alarms.end() ? 0 : f->second));
    const auto a = max_ate_m.find(run.family);
    if (a != max_ate_m.end()) CHECK(ate < a->second);
  }
  CHECK(faulted == 20);
}
