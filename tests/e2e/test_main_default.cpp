// The main job's default as a user runs it: `vifault simulate` with no options (the rendered
// 60 s xr_walk, seed 42) and `vifault run --eval` with its defaults (image frontend, init auto),
// scored against the exact truth.
#include <doctest/doctest.h>

#include <string>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const std::string kExe = VIFAULT_EXE;

// ATE se3 RMSE on the default sequence: 12.0 mm measured on seed 42 (the default); 10.1-13.4 mm
// over seeds 42 and 2-5 (scripts/acceptance_images.sh). The bound is 10 % above the largest.
constexpr double kAteRmseBound_m = 0.015;

double ate_rmse(const fs::path& metrics) {
  return load_json_file(metrics).at(Json::json_pointer("/ate/se3/translation_m/rmse")).get<double>();
}

}  // namespace

TEST_CASE("slow: the rendered 60 s default through vifault run: ATE RMSE below 15 mm; with a "
          "5 s camera blackout above it, with a 1.5 s IMU dropout and mitigation below") {
  test::TempDir d("main_default");
  const fs::path seq = d.path / "seq", run = d.path / "run", drop = d.path / "drop";
  REQUIRE(test::shell_status(kExe + " simulate --out " + seq.string() + " > " +
                             (d.path / "sim.log").string() + " 2>&1") == 0);
  REQUIRE(test::shell_status(kExe + " run --in " + seq.string() + " --eval --out " +
                             run.string() + " > " + (d.path / "run.log").string() + " 2>&1") == 0);
  const Json m = load_json_file(run / "metrics.json");
  const double ate = ate_rmse(run / "metrics.json");
  MESSAGE("default: ATE se3 RMSE " << ate * 1e3 << " mm, started "
                                   << m["initialization"]["started"] << " at "
                                   << m["initialization"]["time_to_first_pose_s"] << " s");
  CHECK(ate < kAteRmseBound_m);
  CHECK(m["initialization"]["started"] == "static");
  CHECK(m["initialization"]["losses"] == 0);
  // The control: the same run with the cameras dark for 5 s from 20 s (measured 25.8 mm).
  write_text_file(d.path / "drop.json",
                  R"({"faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 20},)"
                  R"( "duration": {"frames": 100}}]})");
  REQUIRE(test::shell_status(kExe + " run --in " + seq.string() + " --faults " +
                             (d.path / "drop.json").string() + " --eval --out " + drop.string() +
                             " > " + (d.path / "drop.log").string() + " 2>&1") == 0);
  const double ate_drop = ate_rmse(drop / "metrics.json");
  MESSAGE("with a 5 s blackout: ATE se3 RMSE " << ate_drop * 1e3 << " mm");
  CHECK(ate_drop > kAteRmseBound_m);
  // A 1.5 s IMU dropout from 40 s, in a head turn, with mitigation: within the same bound
  // (measured 12.7 mm; 853 mm while the tracker took the gyro rate held through the gap as its
  // rotation prior, and the filter judged itself lost after it).
  write_text_file(d.path / "gap.json",
                  R"({"faults": [{"id": "g", "type": "imu_dropout", "start": {"time_s": 40},)"
                  R"( "duration": {"samples": 300}}]})");
  const fs::path gap = d.path / "gap";
  REQUIRE(test::shell_status(kExe + " run --in " + seq.string() + " --faults " +
                             (d.path / "gap.json").string() + " --resilience on --eval --out " +
                             gap.string() + " > " + (d.path / "gap.log").string() + " 2>&1") == 0);
  const double ate_gap = ate_rmse(gap / "metrics.json");
  MESSAGE("with a 1.5 s IMU dropout from 40 s: ATE se3 RMSE " << ate_gap * 1e3 << " mm");
  CHECK(ate_gap < kAteRmseBound_m);
  CHECK(load_json_file(gap / "metrics.json")["initialization"]["losses"] == 0);
}
