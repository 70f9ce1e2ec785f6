// vifault inject: the faulted EuRoC folder, read back by core, consistent with the event log;
// ground truth untouched; deterministic bytes; the CLI's exit status.
#include <doctest/doctest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/stat.h>

#include "cli_util.hpp"
#include "fault_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/faults/faulted_sequence.hpp"

using namespace vifault;
using namespace vifault::faults;
namespace fs = std::filesystem;
using vifault::test::TempDir;

namespace {

const char* kPlan = R"({"seed": 3, "faults": [
  {"id": "left_out", "type": "camera_drop", "start": {"frame": 5}, "duration": {"frames": 5}, "streams": ["cam0"]},
  {"id": "grain", "type": "camera_noise", "sigma": 20, "start": {"frame": 20}, "duration": {"frames": 3}},
  {"id": "stuck", "type": "camera_freeze", "start": {"frame": 30}, "duration": {"frames": 2}, "streams": ["cam1"]},
  {"id": "lag", "type": "camera_time_offset", "offset_s": 0.01, "start": {"frame": 35}, "duration": {"frames": 1}},
  {"id": "gap", "type": "imu_dropout", "start": {"sample": 100}, "duration": {"samples": 20}},
  {"id": "drift", "type": "imu_bias_drift", "gyro_rate": 0.05, "start": {"time_s": 1}, "duration": "end"}]})";

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Row {
  TimeNs t_ns;
  std::string stream;
  std::int64_t index;
  std::string fault_id, type, action;
};

std::vector<Row> read_events(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "t_ns,stream,index,fault_id,type,action");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    REQUIRE(f.size() == 6);
    rows.push_back({std::stoll(f[0]), f[1], std::stoll(f[2]), f[3], f[4], f[5]});
  }
  return rows;
}

}  // namespace

TEST_CASE("inject: faulted EuRoC folder read back by core, consistent with the event log") {
  TempDir tmp("inject");
  const Sequence in = vifault::test::write_sequence_with_images(tmp.path / "seq", vifault::test::make_sequence(40));
  const FaultPlan plan = vifault::test::plan_from(kPlan);
  const fs::path out_dir = tmp.path / "out";
  write_faulted_sequence(in, plan, out_dir, false, "test plan");
  const Sequence out = read_euroc(out_dir);
  CHECK(out.has_images);

  // Frames: cam0 loses 5..9; frame 35 moves by +10 ms on both cameras.
  REQUIRE(out.cam0.t_ns.size() == 35);
  REQUIRE(out.cam1.t_ns.size() == 40);
  std::set<TimeNs> cam0_t(out.cam0.t_ns.begin(), out.cam0.t_ns.end());
  for (std::size_t i = 0; i < 40; ++i) {
    const TimeNs t = in.cam0.t_ns[i] + (i == 35 ? 10000000 : 0);
    CHECK(cam0_t.count(t) == ((i >= 5 && i < 10) ? 0u : 1u));
    CHECK(out.cam1.t_ns[i] == t);
    CHECK(out.cam1.filenames[i] == std::to_string(t) + ".png");
  }
  for (std::size_t i = 5; i < 10; ++i)
    CHECK(!fs::exists(out_dir / "mav0/cam0/data" / in.cam0.filenames[i]));
  // Images: unchanged ones are hard links (or copies) of the input; modified ones match the
  // in-memory injector exactly.
  FaultInjector mem = FaultInjector::for_sequence(plan, in, "test plan");
  (void)mem.apply_imu(in.imu);
  std::size_t j0 = 0;
  for (std::size_t i = 0; i < 40; ++i) {
    CAPTURE(i);
    StereoFrame f{in.cam0.t_ns[i], static_cast<std::int64_t>(i), in.load_image(0, i), in.load_image(1, i)};
    const cv::Mat l0 = f.left, r0 = f.right;
    mem.apply_frame(f);
    const cv::Mat r = out.load_image(1, i);
    CHECK(cv::countNonZero(r != f.right) == 0);
    if (f.left.empty()) continue;
    const cv::Mat l = out.load_image(0, j0);
    CHECK(cv::countNonZero(l != f.left) == 0);
    const bool modified = i >= 20 && i < 23;
    CHECK((cv::countNonZero(l != l0) > 0) == modified);
    if (!modified && i != 35) {
      CHECK(file_bytes(out.image_path(0, j0)) == file_bytes(in.image_path(0, i)));
      struct stat a {}, b {};
      ::stat(out.image_path(0, j0).c_str(), &a);
      ::stat(in.image_path(0, i).c_str(), &b);
      CHECK(a.st_ino == b.st_ino);  // hard link on the same file system
    }
    ++j0;
  }
  CHECK(file_bytes(out_dir / "fault_events.csv") == mem.events_csv());

  // IMU: 20 samples removed, drift from 1 s on.
  REQUIRE(out.imu.size() == in.imu.size() - 20);
  std::map<TimeNs, ImuSample> by_t;
  for (const auto& m : out.imu) by_t[m.t_ns] = m;
  for (std::size_t i = 0; i < in.imu.size(); ++i) {
    CAPTURE(i);
    if (i >= 100 && i < 120) {
      CHECK(by_t.count(in.imu[i].t_ns) == 0);
      continue;
    }
    const double dt = i >= 200 ? ns_to_s(in.imu[i].t_ns - in.imu[200].t_ns) : 0.0;
    CHECK((by_t.at(in.imu[i].t_ns).omega_B - in.imu[i].omega_B - Vec3::Constant(0.05 * dt)).norm() < 1e-12);
  }

  // Ground truth and sensor files byte for byte.
  for (const char* f : {"mav0/state_groundtruth_estimate0/data.csv", "mav0/cam0/sensor.yaml",
                        "mav0/cam1/sensor.yaml", "mav0/imu0/sensor.yaml", "mav0/body.yaml"})
    CHECK(file_bytes(out_dir / f) == file_bytes(tmp.path / "seq" / f));

  // Event log consistent with the output.
  const auto rows = read_events(out_dir / "fault_events.csv");
  std::set<std::int64_t> cam0_dropped, imu_removed;
  std::map<std::string, int> per_fault;
  for (const auto& r : rows) {
    ++per_fault[r.fault_id];
    if (r.stream == "cam0" && r.action == "dropped") cam0_dropped.insert(r.index);
    if (r.stream == "imu" && r.action == "removed") imu_removed.insert(r.index);
    CHECK(r.t_ns == (r.stream == "imu" ? in.imu[static_cast<std::size_t>(r.index)].t_ns
                                       : in.cam0.t_ns[static_cast<std::size_t>(r.index)]));
  }
  CHECK(cam0_dropped == std::set<std::int64_t>{5, 6, 7, 8, 9});
  CHECK(imu_removed.size() == 20);
  CHECK(per_fault["grain"] == 6);
  CHECK(per_fault["stuck"] == 2);
  CHECK(per_fault["lag"] == 2);
  CHECK(per_fault["drift"] == static_cast<int>(in.imu.size()) - 200 - 0);
  const Json summary = load_json_file(out_dir / "fault_summary.json");
  CHECK(summary["faults"][0]["counts"]["cam0"]["dropped"] == 5);
  CHECK(summary["imu_samples_out"] == static_cast<long long>(out.imu.size()));
  // The effective plan parses again.
  CHECK(to_json(load_fault_plan(out_dir / "fault_plan.json")).dump() == to_json(plan).dump());

  // Deterministic bytes, refused without --force.
  const fs::path out2 = tmp.path / "out2";
  write_faulted_sequence(in, plan, out2, false, "test plan");
  for (const auto& e : fs::recursive_directory_iterator(out_dir)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), out_dir);
    if (rel == "vifault.json") continue;  // names its source folder
    CAPTURE(rel);
    CHECK(file_bytes(e.path()) == file_bytes(out2 / rel));
  }
  CHECK_THROWS_AS(write_faulted_sequence(in, plan, out2, false, "test plan"), InputError);
  CHECK_NOTHROW(write_faulted_sequence(in, plan, out2, true, "test plan"));
}

TEST_CASE("inject: sequences without images: camera faults act on the time stamp lists") {
  TempDir tmp("inject_noimg");
  Sequence s = vifault::test::make_sequence(40);
  write_euroc_metadata(tmp.path / "seq", s);
  write_text_file(tmp.path / "seq" / "vifault.json", "{\"has_images\": false}\n");
  const Sequence in = read_euroc(tmp.path / "seq");
  REQUIRE(!in.has_images);
  write_faulted_sequence(in, vifault::test::plan_from(kPlan), tmp.path / "out", false);
  const Sequence out = read_euroc(tmp.path / "out");
  CHECK(!out.has_images);
  CHECK(out.cam0.t_ns.size() == 35);
  CHECK(out.cam1.t_ns.size() == 40);
  CHECK(out.imu.size() == in.imu.size() - 20);
  const auto rows = read_events(tmp.path / "out" / "fault_events.csv");
  int noise = 0;
  for (const auto& r : rows) noise += r.fault_id == "grain";
  CHECK(noise == 6);  // logged although no pixels exist
  CHECK(fs::is_empty(tmp.path / "out" / "mav0/cam0/data"));
}

TEST_CASE("inject CLI: exit 0 on success, exit 2 with a clear message for bad plans") {
  TempDir tmp("inject_cli");
  Sequence s = vifault::test::make_sequence(40);
  write_euroc_metadata(tmp.path / "seq", s);
  write_text_file(tmp.path / "seq" / "vifault.json", "{\"has_images\": false}\n");
  write_text_file(tmp.path / "good.json", kPlan);
  // stdout and stderr together, as a user sees them.
  test::CliOptions merged;
  merged.merge = true;
  auto run_cli = [&](const std::string& args) { return test::run_cli(VIFAULT_EXE, args, merged); };
  const std::string io = " --in " + (tmp.path / "seq").string() + " --out " + (tmp.path / "out").string();
  CHECK(run_cli("inject" + io + " --faults " + (tmp.path / "good.json").string()).rc == 0);
  CHECK(fs::exists(tmp.path / "out" / "fault_events.csv"));
  // Existing output without --force: exit 2; with --force: 0.
  CHECK(run_cli("inject" + io + " --faults " + (tmp.path / "good.json").string()).rc == 2);
  CHECK(run_cli("inject" + io + " --force --faults " + (tmp.path / "good.json").string()).rc == 0);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"({"faults": [{"id": "x", "type": "camera_dorp", "start": {"frame": 1}, "duration": "end"}]})", "unknown fault type"},
      {R"({"faults": [{"id": "late", "type": "camera_drop", "start": {"frame": 40}, "duration": "end"}]})", "fault 'late': key 'faults[0].start.frame'"},
      {R"({"faults": [{"id": "p", "type": "camera_random_drop", "probability": 3, "start": {"frame": 1}, "duration": "end"}]})", "fault 'p': key 'faults[0].probability'"},
      {R"({"faults": [{"id": "i", "type": "imu_noise", "factor": 5, "start": {"frame": 1}, "duration": "end"}]})", "fault 'i': key 'faults[0].start.frame'"},
      {R"({"faults": [)", "invalid JSON"},
  };
  for (const auto& item : bad) {
    const std::string& json = item.first;  // (not a structured binding: CAPTURE captures it)
    const auto& msg = item.second;
    CAPTURE(json);
    write_text_file(tmp.path / "bad.json", json);
    const test::CliResult r =
        run_cli("inject" + io + "_bad --faults " + (tmp.path / "bad.json").string());
    CHECK(r.rc == 2);
    const std::string& text = r.out;
    CAPTURE(text);
    CHECK(text.find("vifault: error:") != std::string::npos);
    CHECK(text.find(msg) != std::string::npos);
    CHECK(!fs::exists(tmp.path / "out_bad"));
  }
}
