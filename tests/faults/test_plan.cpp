// Fault plan parsing and validation: every invalid plan names the fault id and the key.
#include <doctest/doctest.h>

#include <set>
#include <string>
#include <utility>
#include <variant>

#include "fault_test_util.hpp"
#include "vifault/core/error.hpp"

using namespace vifault;
using namespace vifault::faults;
using vifault::test::make_sequence;
using vifault::test::plan_from;

namespace {

// The message of the InputError thrown by f ("" if none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string plan_error(const std::string& json) {
  return error_of([&] { plan_from(json); });
}

std::string window_error(const std::string& json, int frames = 200) {
  const Sequence s = make_sequence(frames);
  return error_of([&] { vifault::test::injector_for(json, s); });
}

}  // namespace

TEST_CASE("plan: the documented example plan parses with the intended fields") {
  const FaultPlan p = plan_from(R"({"seed": 7, "faults": [
    {"id": "blackout", "type": "camera_drop", "start": {"frame": 500}, "duration": {"frames": 50}},
    {"id": "shake", "type": "imu_noise", "start": {"time_s": 25}, "duration": {"samples": 200}, "factor": 5},
    {"id": "drift", "type": "imu_bias_drift", "start": {"time_s": 0}, "duration": "end", "gyro_rate": 0.01}]})");
  CHECK(p.seed == 7);
  REQUIRE(p.faults.size() == 3);
  CHECK(std::holds_alternative<CameraDrop>(p.faults[0].params));
  CHECK(p.faults[0].type_name() == "camera_drop");
  CHECK(p.faults[0].start.kind == FaultStart::Kind::kFrame);
  CHECK(p.faults[0].start.index == 500);
  CHECK(p.faults[0].duration.count == 50);
  CHECK(std::get<ImuNoiseFault>(p.faults[1].params).factor == 5.0);
  CHECK(p.faults[1].start.time_s == 25.0);
  CHECK(p.faults[1].duration.kind == FaultDuration::Kind::kSamples);
  CHECK(p.faults[2].duration.kind == FaultDuration::Kind::kEnd);
  CHECK(std::get<ImuBiasDrift>(p.faults[2].params).gyro_rate == Vec3::Constant(0.01));
  CHECK(std::get<ImuBiasDrift>(p.faults[2].params).accel_rate == Vec3::Zero());
}

TEST_CASE("plan: one descriptor per type, in the order of FaultParams") {
  const std::vector<std::string> names = all_fault_type_names();
  REQUIRE(names.size() == std::variant_size_v<FaultParams>);
  CHECK(std::set<std::string>(names.begin(), names.end()).size() == names.size());
  const std::set<std::string> pixel = {"camera_noise", "camera_occlusion", "camera_exposure",
                                       "camera_blur",  "camera_freeze",    "camera_desync"};
  auto spec_of = [](FaultParams params) {
    FaultSpec f;
    f.params = std::move(params);
    return f;
  };
  auto check = [&](const FaultSpec& f, const std::string& name) {
    CAPTURE(name);
    CHECK(f.type_name() == name);
    CHECK(f.is_camera() == (name.rfind("camera_", 0) == 0));
    CHECK(f.is_pixel() == (pixel.count(name) == 1));
  };
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (check(spec_of(FaultParams(std::in_place_index<I>)), names[I]), ...);
  }
  (std::make_index_sequence<std::variant_size_v<FaultParams>>{});
}

TEST_CASE("plan: to_json gives the effective plan, which parses back to the same plan") {
  const FaultPlan p = plan_from(R"({"seed": 3, "faults": [
    {"id": "a", "type": "camera_random_drop", "start": {"time_s": 1.5}, "duration": {"time_s": 2}, "probability": 0.25, "streams": ["cam1"]},
    {"id": "b", "type": "imu_bias_step", "start": {"sample": 10}, "duration": "end", "gyro_offset": [0.1, 0, -0.1], "seed": 9}]})");
  const Json j = to_json(p);
  const FaultPlan q = parse_fault_plan(j, "roundtrip");
  CHECK(to_json(q).dump() == j.dump());
  CHECK(q.faults[0].cam0 == false);
  CHECK(q.faults[0].cam1 == true);
  CHECK(q.faults[1].seed == 9);
  CHECK(std::get<ImuBiasStep>(q.faults[1].params).gyro_offset == Vec3(0.1, 0.0, -0.1));
}

TEST_CASE("plan: every fault type has an example plan in plans/ that parses and resolves") {
  const std::filesystem::path dir = std::filesystem::path(VIFAULT_SOURCE_DIR) / "plans";
  const Sequence s = make_sequence(1400);  // 70 s, longer than every example window
  for (const std::string& name : all_fault_type_names()) {
    CAPTURE(name);
    const auto file = dir / (name + ".json");
    REQUIRE(std::filesystem::exists(file));
    const FaultPlan p = load_fault_plan(file);
    bool has = false;
    for (const auto& f : p.faults) has = has || f.type_name() == name;
    CHECK(has);
    CHECK_NOTHROW(FaultInjector::for_sequence(p, s, file.string()));
  }
  // The paper's Table 1 configurations.
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "paper")) {
    CAPTURE(e.path());
    const FaultPlan p = load_fault_plan(e.path());
    CHECK_NOTHROW(FaultInjector::for_sequence(p, s, e.path().string()));
    ++n;
  }
  CHECK(n >= 31);  // 3 + 3 + 6 + 5 + 4 + 3 + 3 + 3 + 1 configurations
}

TEST_CASE("plan: invalid plans name the fault id and the key") {
  auto check = [](const std::string& json, const std::string& id, const std::string& key) {
    const std::string e = plan_error(json);
    CAPTURE(json);
    CAPTURE(e);
    CHECK(!e.empty());
    CHECK(e.find("fault '" + id + "'") != std::string::npos);
    CHECK(e.find(key) != std::string::npos);
  };
  const std::string w = R"("start": {"frame": 1}, "duration": {"frames": 2})";
  const std::string wi = R"("start": {"sample": 1}, "duration": {"samples": 2})";
  check(R"({"faults": [{"id": "x", "type": "camera_dorp", )" + w + "}]}", "x", "unknown fault type 'camera_dorp'");
  check(R"({"faults": [{"id": "x", "type": "camera_drop", "sigma": 3, )" + w + "}]}", "x", "faults[0].sigma': unknown key");
  check(R"({"faults": [{"id": "p", "type": "camera_random_drop", "probability": 1.5, )" + w + "}]}", "p", "faults[0].probability");
  check(R"({"faults": [{"id": "p", "type": "imu_spike", "probability": -0.1, "gyro_magnitude": 1, )" + wi + "}]}", "p", "faults[0].probability");
  check(R"({"faults": [{"id": "n", "type": "camera_noise", "sigma": -2, )" + w + "}]}", "n", "negative sigma");
  check(R"({"faults": [{"id": "j", "type": "imu_jitter", "sigma_s": -2, )" + wi + "}]}", "j", "faults[0].sigma_s");
  check(R"({"faults": [{"id": "i", "type": "imu_noise", "factor": 5, )" + w + "}]}", "i",
        "faults[0].start.frame': a camera frame index given for an IMU fault");
  check(R"({"faults": [{"id": "i", "type": "imu_dropout", "start": {"sample": 1}, "duration": {"frames": 3}}]})", "i",
        "faults[0].duration.frames': a camera frame count given for an IMU fault");
  check(R"({"faults": [{"id": "c", "type": "camera_drop", )" + wi + "}]}", "c",
        "faults[0].start.sample': an IMU sample index given for a camera fault");
  check(R"({"faults": [{"id": "f", "type": "imu_noise", "factor": 0.5, )" + wi + "}]}", "f", "faults[0].factor");
  check(R"({"faults": [{"id": "f", "type": "imu_noise", )" + wi + "}]}", "f", "faults[0].factor': missing");
  check(R"({"faults": [{"id": "s", "type": "camera_drop", "streams": ["imu"], )" + w + "}]}", "s", "faults[0].streams");
  check(R"({"faults": [{"id": "s", "type": "imu_scale", "factor": 2, "streams": ["cam0"], )" + wi + "}]}", "s", "faults[0].streams");
  check(R"({"faults": [{"id": "d", "type": "camera_desync", )" + w + "}]}", "d", "exactly one camera");
  check(R"({"faults": [{"id": "t", "type": "camera_drop", "start": {"frame": 1}}]})", "t", "faults[0].duration': missing");
  check(R"({"faults": [{"id": "t", "type": "camera_drop", "start": {"frame": 1, "time_s": 2}, "duration": "end"}]})", "t", "faults[0].start");
  check(R"({"faults": [{"id": "t", "type": "camera_drop", "start": {"frame": -1}, "duration": "end"}]})", "t", "faults[0].start.frame");
  check(R"({"faults": [{"id": "t", "type": "camera_drop", "start": {"frame": 1}, "duration": "forever"}]})", "t", "faults[0].duration");
  check(R"({"faults": [{"id": "b", "type": "imu_bias_drift", )" + wi + "}]}", "b", "gyro_rate");
  check(R"({"faults": [{"id": "b", "type": "imu_bias_drift", "gyro_rate": [1, 2], )" + wi + "}]}", "b", "faults[0].gyro_rate");
  check(R"({"faults": [{"id": "o", "type": "camera_occlusion", "fraction": 0, )" + w + "}]}", "o", "faults[0].fraction");
  check(R"({"faults": [{"id": "o", "type": "camera_blur", "kernel": "box", )" + w + "}]}", "o", "faults[0].kernel");
  check(R"({"faults": [{"id": "k", "type": "camera_drop", )" + w + R"(}, {"id": "k", "type": "camera_drop", )" + w + "}]}", "k", "duplicate fault id");
  // Plan-level problems.
  CHECK(plan_error(R"({"faults": [], "sed": 1})").find("key 'sed'") != std::string::npos);
  CHECK(plan_error(R"({"seed": 1})").find("key 'faults': missing") != std::string::npos);
  CHECK(plan_error(R"({"faults": [{"type": "camera_drop"}]})").find("faults[0].id") != std::string::npos);
}

TEST_CASE("plan: all problems are listed in one error") {
  const std::string e = plan_error(R"({"faults": [
    {"id": "a", "type": "camera_random_drop", "probability": 2, "start": {"frame": 0}, "duration": "end"},
    {"id": "b", "type": "imu_noise", "factor": 5, "start": {"frame": 0}, "duration": "end", "colour": 1}]})");
  CHECK(e.find("3 problems") != std::string::npos);
  CHECK(e.find("fault 'a': key 'faults[0].probability'") != std::string::npos);
  CHECK(e.find("fault 'b': key 'faults[1].start.frame'") != std::string::npos);
  CHECK(e.find("fault 'b': key 'faults[1].colour': unknown key") != std::string::npos);
}

TEST_CASE("plan: windows outside the sequence are rejected, naming id and key") {
  // 200 frames (10 s), 2000 IMU samples.
  auto has = [](const std::string& e, const std::string& s) {
    CAPTURE(e);
    return e.find(s) != std::string::npos;
  };
  CHECK(has(window_error(R"({"faults": [{"id": "late", "type": "camera_drop", "start": {"frame": 200}, "duration": {"frames": 1}}]})"),
            "fault 'late': key 'faults[0].start.frame': frame 200 is outside the sequence (frames 0..199)"));
  CHECK(has(window_error(R"({"faults": [{"id": "long", "type": "camera_drop", "start": {"frame": 190}, "duration": {"frames": 11}}]})"),
            "fault 'long': key 'faults[0].duration.frames'"));
  CHECK(window_error(R"({"faults": [{"id": "ok", "type": "camera_drop", "start": {"frame": 190}, "duration": {"frames": 10}}]})").empty());
  CHECK(has(window_error(R"({"faults": [{"id": "s", "type": "imu_dropout", "start": {"sample": 2000}, "duration": "end"}]})"),
            "fault 's': key 'faults[0].start.sample'"));
  CHECK(has(window_error(R"({"faults": [{"id": "t", "type": "imu_dropout", "start": {"time_s": 10.5}, "duration": "end"}]})"),
            "fault 't': key 'faults[0].start.time_s'"));
  CHECK(has(window_error(R"({"faults": [{"id": "t", "type": "imu_dropout", "start": {"time_s": 9}, "duration": {"time_s": 2}}]})"),
            "fault 't': key 'faults[0].duration.time_s'"));
}

TEST_CASE("plan: windows resolve to the intended frame and sample indices") {
  const Sequence s = make_sequence(200);
  const FaultPlan p = plan_from(R"({"faults": [
    {"id": "a", "type": "camera_drop", "start": {"frame": 100}, "duration": {"frames": 50}},
    {"id": "b", "type": "imu_noise", "factor": 5, "start": {"sample": 1000}, "duration": {"samples": 200}},
    {"id": "c", "type": "camera_drop", "start": {"time_s": 2.5}, "duration": {"time_s": 1.0}},
    {"id": "d", "type": "imu_dropout", "start": {"time_s": 2.5}, "duration": {"samples": 50}},
    {"id": "e", "type": "imu_bias_drift", "gyro_rate": 0.01, "start": {"time_s": 0}, "duration": "end"}]})");
  const auto w = resolve_windows(p, s.cam0.t_ns, vifault::test::imu_times(s));
  CHECK(w[0].first == 100);
  CHECK(w[0].last == 150);
  CHECK(w[1].first == 1000);
  CHECK(w[1].last == 1200);
  CHECK(w[2].first == 50);  // 2.5 s at 20 Hz
  CHECK(w[2].last == 70);
  CHECK(w[3].first == 500);  // 2.5 s at 200 Hz
  CHECK(w[3].last == 550);
  CHECK(w[4].first == 0);
  CHECK(w[4].last == 2000);
  CHECK(w[4].t_start_ns == vifault::test::kT0);
}
