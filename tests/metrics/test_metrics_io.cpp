#include <doctest/doctest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "cli_util.hpp"
#include "metrics_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;
using vifault::test::make_trajectory;
namespace fs = std::filesystem;

namespace {
const EvalOptions kDefaults;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("association: a gap lowers coverage; matched counts every estimate pose") {
  const auto ref = make_trajectory(2000, 200.0);  // 10 s at 200 Hz
  std::vector<StampedPose> est;
  for (std::size_t i = 0; i < ref.size(); i += 10) {  // 20 Hz, none in [4, 6) s
    if (i >= 800 && i < 1200) continue;
    est.push_back(ref[i]);
  }
  const Association a = associate(est, ref, {});
  CHECK(a.est_count == 160);
  CHECK(a.matched == 160);
  for (const auto& p : a.pairs) CHECK(ref[p.ref_index].t_ns == est[p.est_index].t_ns);
  // Covered: reference stamps within 25 ms (half the estimate period) of an estimate:
  // [0, 3.975] s (796 stamps) and [5.975, 9.975] s (801 stamps; the last estimate is at 9.95 s).
  CHECK(a.coverage == doctest::Approx(1597.0 / 2000.0).epsilon(1e-12));
  const Evaluation ev = evaluate(est, ref, kDefaults);
  CHECK(ev.ate[0].translation_m.max < 1e-9);
  CHECK(to_json(ev)["association"]["coverage"].get<double>() == doctest::Approx(0.7985));
}

TEST_CASE("association: nearest reference stamp, tolerance and time offset") {
  std::vector<StampedPose> ref(2), est(1);
  ref[0].t_ns = 0;
  ref[1].t_ns = 20'000'000;
  est[0].t_ns = 10'400'000;
  CHECK(associate(est, ref, {0.011, 0.0}).pairs.at(0).ref_index == 1);
  est[0].t_ns = 10'000'000;  // a tie goes to the earlier stamp
  CHECK(associate(est, ref, {0.011, 0.0}).pairs.at(0).ref_index == 0);
  CHECK(associate(est, ref, {0.009, 0.0}).matched == 0);
  CHECK(associate(est, ref, {0.009, 0.002}).pairs.at(0).ref_index == 1);  // 12 ms -> nearest 20 ms
  CHECK(associate(est, ref, {0.009, -0.002}).pairs.at(0).ref_index == 0);  // 8 ms -> nearest 0

  const auto r = make_trajectory(200, 20.0);
  auto late = r;  // the estimate's clock runs 30 ms behind
  for (auto& sp : late) sp.t_ns -= 30'000'000;
  const std::string msg = error_of([&] { evaluate(late, r, kDefaults); });
  CHECK(msg.find("--offset") != std::string::npos);
  EvalOptions o;
  o.offset_s = 0.03;
  const Evaluation ev = evaluate(late, r, o);
  CHECK(ev.association.matched == 200);
  CHECK(ev.ate[0].translation_m.max < 1e-9);
  auto jitter = r;
  for (std::size_t i = 0; i < jitter.size(); ++i) jitter[i].t_ns += (i % 2 ? 4'000'000 : -4'000'000);
  CHECK(associate(jitter, r, {}).matched == 200);
  CHECK(associate(jitter, r, {0.003, 0.0}).matched == 0);
  auto unsorted = r;
  std::swap(unsorted[3], unsorted[4]);
  CHECK_THROWS_AS(associate(unsorted, r, {}), InputError);
}

TEST_CASE("evaluation options: strict JSON, validation lists problems, round trip") {
  EvalOptions o;
  o.align = {"sim3", "posyaw"};
  o.rpe_deltas = {"5f", "2m"};
  o.fault_windows = {{"a", "imu_noise", 5, 9}};
  const Json j = to_json(o);
  CHECK(to_json(parse_eval_options(j, "o.json")).dump() == j.dump());
  CHECK(error_of([] { parse_eval_options(parse_json_text(R"({"allign": ["se3"]})", "o.json"), "o.json"); })
            .find("allign") != std::string::npos);
  CHECK(error_of([] { parse_eval_options(parse_json_text(R"({"align": ["sim4"]})", "o.json"), "o.json"); })
            .find("sim4") != std::string::npos);
  CHECK(error_of([] { parse_eval_options(parse_json_text(R"({"align_fit": {"mode": "firstn"}})", "o.json"), "o.json"); })
            .find("mode") != std::string::npos);
  CHECK_THROWS_AS(parse_eval_options(parse_json_text(R"({"fault_windows": [{"id": "x"}]})", "o.json"), "o.json"), InputError);
  EvalOptions bad;
  bad.max_dt_s = -1.0;
  bad.rpe_deltas = {"1q"};
  bad.align = {"se3", "se3"};
  CHECK(bad.validate().size() == 3);
  CHECK_THROWS_AS(evaluate({}, make_trajectory(10, 10.0), kDefaults), InputError);
  CHECK_THROWS_AS(evaluate(make_trajectory(10, 10.0), make_trajectory(10, 10.0), bad), InputError);
}

TEST_CASE("evaluation: the same inputs give the same bytes") {
  const auto ref = make_trajectory(500, 20.0);
  auto est = ref;
  for (std::size_t i = 0; i < est.size(); ++i) est[i].T.p += Vec3(1e-3 * double(i % 7), 0.01, 0.0);
  EvalOptions o;
  o.align = {"se3", "sim3", "posyaw", "none"};
  o.rpe_deltas = {"1f", "0.5s", "1m"};
  const Evaluation a = evaluate(est, ref, o), b = evaluate(est, ref, o);
  CHECK(to_json(a).dump() == to_json(b).dump());
  CHECK(error_series_csv(a) == error_series_csv(b));
  const Json j = to_json(a);
  for (const char* m : {"se3", "sim3", "posyaw", "none"}) {
    CHECK(j["ate"][m]["translation_m"]["mean"].is_number());
    CHECK(j["ate"][m]["rotation_deg"]["rmse"].is_number());
  }
  CHECK(j["rpe"]["0.5s"]["translation_m"]["mean"].is_number());
  CHECK(j["association"]["matched"] == 500);
  CHECK(j["growth"]["rate_mean_m_per_s"].is_number());
  const std::string csv = error_series_csv(a);
  CHECK(csv.substr(0, csv.find('\n')) ==
        "t_ns,t_s,finite,se3_translation_m,se3_rotation_deg,sim3_translation_m,sim3_rotation_deg,"
        "posyaw_translation_m,posyaw_rotation_deg,none_translation_m,none_rotation_deg");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 501);
}

TEST_CASE("malformed trajectory files give file:line errors") {
  test::TempDir dir("metrics_bad");
  write_text_file(dir.path / "bad.txt", "# t x y z qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n");
  CHECK(error_of([&] { read_trajectory(dir.path / "bad.txt"); }).find("bad.txt:3") != std::string::npos);
}

#ifdef VIFAULT_BIN
TEST_CASE("vifault eval: writes metrics and series, refuses to overwrite, exit 2 on bad input") {
  test::TempDir dir("metrics_cli");
  const fs::path d = dir.path, err = d / "cli.stderr.txt";
  test::CliOptions cli;
  cli.capture = d;  // stderr in err
  auto run = [&](const std::string& args) { return test::run_cli(VIFAULT_BIN, args, cli).rc; };
  const auto traj = make_trajectory(400, 20.0);
  std::vector<GroundTruthState> gt(traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    gt[i].t_ns = traj[i].t_ns;
    gt[i].T_W_B = traj[i].T;
  }
  write_groundtruth_csv(d / "gt.csv", gt);
  auto est = traj;
  for (auto& sp : est) sp.T.p.z() += 0.05;
  write_tum(d / "est.txt", est);
  write_text_file(d / "faults.csv", "t_ns,stream,index,fault_id,type,action\n" +
                                        std::to_string(traj[100].t_ns) + ",cam0,100,d,camera_drop,start\n" +
                                        std::to_string(traj[150].t_ns) + ",cam0,150,d,camera_drop,end\n");
  const std::string io = "--est " + (d / "est.txt").string() + " --ref " + (d / "gt.csv").string();
  const std::string out = " --out " + (d / "m.json").string() + " --series " + (d / "s.csv").string();
  const std::string opts = " --align none --align se3 --rpe-delta 1f --rpe-delta 0.5s --faults " +
                           (d / "faults.csv").string();
  REQUIRE(run("eval " + io + out + opts) == 0);
  const Json j = load_json_file(d / "m.json");
  CHECK(j["ate"]["none"]["translation_m"]["mean"].get<double>() == doctest::Approx(0.05).epsilon(1e-6));
  CHECK(j["ate"]["se3"]["translation_m"]["max"].get<double>() < 1e-6);
  CHECK(j["association"]["matched"] == 400);
  CHECK(j["rpe"]["0.5s"]["pairs"] == 40);  // (0,10) .. (380,390), and (390,399) within 10 %
  CHECK(j["fault_windows"][0]["id"] == "d");
  CHECK(j["fault_windows"][0]["t1_s"].get<double>() == doctest::Approx(7.5));
  const std::string first = read_text_file(d / "m.json"), series = read_text_file(d / "s.csv");

  CHECK(run("eval " + io + out + opts) == 2);  // exists
  CHECK(read_text_file(err).find("vifault: error:") != std::string::npos);
  CHECK(read_text_file(err).find("--force") != std::string::npos);
  REQUIRE(run("eval " + io + out + opts + " --force") == 0);
  CHECK(read_text_file(d / "m.json") == first);  // deterministic
  CHECK(read_text_file(d / "s.csv") == series);

  const std::string o2 = " --out " + (d / "m2.json").string();
  CHECK(run("eval --est " + (d / "missing.txt").string() + " --ref " + (d / "gt.csv").string() + o2) == 2);
  CHECK(read_text_file(err).find("missing.txt") != std::string::npos);
  CHECK(run("eval " + io + o2 + " --align sim4") == 2);
  CHECK(read_text_file(err).find("sim4") != std::string::npos);
  CHECK(run("eval " + io + o2 + " --rpe-delta 3x") == 2);
  CHECK(run("eval " + io + o2 + " --max-dt -1") == 2);
  CHECK(run("eval " + io + o2 + " --align-first 10 --align-window 0:5") == 2);
  CHECK(run("eval " + io + o2 + " --offset 100") == 2);  // nothing matches
  write_text_file(d / "bad.txt", "0.0 1 2 3\n");
  CHECK(run("eval --est " + (d / "bad.txt").string() + " --ref " + (d / "gt.csv").string() + o2) == 2);
  CHECK(read_text_file(err).find("bad.txt:1") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "m2.json"));
}
#endif
