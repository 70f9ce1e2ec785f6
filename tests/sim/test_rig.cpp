// Rigs as inputs: Kalibr files read and checked (core/rig.hpp), the head frame of a rig, and
// `vifault simulate --rig` on the shipped rigs.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "cli_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rig.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/generators.hpp"
#include "vifault/sim/simulate.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const fs::path kRigs = VIFAULT_RIGS_DIR;

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A copy of a shipped rig with `from` replaced by `to` (once, must be present) in `file`.
fs::path mutated(const fs::path& dir, const std::string& rig, const std::string& file,
                 const std::string& from, const std::string& to) {
  fs::create_directories(dir);
  for (const char* f : {"camchain-imucam.yaml", "imu.yaml"}) fs::copy_file(kRigs / rig / f, dir / f);
  std::string text = slurp(dir / file);
  const auto at = text.find(from);
  REQUIRE_MESSAGE(at != std::string::npos, from);
  text.replace(at, from.size(), to);
  spit(dir / file, text);
  return dir;
}

}  // namespace

TEST_CASE("rig: rigs/euroc is the default rig to the last digit") {
  const Rig rig = read_kalibr_rig(kRigs / "euroc");
  const CameraCalib want[2] = {euroc_cam0(), euroc_cam1()};
  const CameraCalib* got[2] = {&rig.cam0, &rig.cam1};
  for (int c = 0; c < 2; ++c) {
    CAPTURE(c);
    CHECK(got[c]->model.model() == DistortionModel::kRadTan);
    CHECK(got[c]->model.width() == 752);
    CHECK(got[c]->model.intrinsics() == want[c].model.intrinsics());
    CHECK(got[c]->model.distortion() == want[c].model.distortion());
    CHECK((got[c]->T_B_C.matrix() - want[c].T_B_C.matrix()).norm() < 1e-12);
  }
  const ImuCalib def;
  CHECK(rig.imu.rate_hz == 200.0);
  CHECK(rig.imu.noise.gyro_noise_density == def.noise.gyro_noise_density);
  CHECK(rig.imu.noise.accel_random_walk == def.noise.accel_random_walk);
}

TEST_CASE("rig: rigs/xr_headset is a canted equidistant pair at 1 kHz") {
  const Rig rig = read_kalibr_rig(kRigs / "xr_headset");
  CHECK(rig.cam0.model.model() == DistortionModel::kEquidistant);
  CHECK(rig.cam1.model.width() == 640);
  CHECK(rig.imu.rate_hz == 1000.0);
  // The optical axes are 40 degrees apart, the cameras 10 cm.
  const Vec3 z0 = rig.cam0.T_B_C.q * Vec3::UnitZ(), z1 = rig.cam1.T_B_C.q * Vec3::UnitZ();
  CHECK(std::acos(z0.dot(z1)) * 180.0 / M_PI == doctest::Approx(40.0).epsilon(1e-9));
  CHECK((rig.cam0.T_B_C.p - rig.cam1.T_B_C.p).norm() == doctest::Approx(0.1).epsilon(1e-9));
  CHECK(cameras_overlap(rig.cam0, rig.cam1));
}

TEST_CASE("rig: a bad rig is an error naming the file and the key") {
  test::TempDir d("rig_bad");
  struct Case {
    const char* name;
    const char* file;
    std::string from, to;
    const char* want;
  };
  const std::string cam = "camchain-imucam.yaml", imu = "imu.yaml";
  const std::vector<Case> cases = {
      {"camera model", "camchain-imucam.yaml", "camera_model: pinhole", "camera_model: omni", "cam0: key 'camera_model'"},
      {"distortion model", "camchain-imucam.yaml", "distortion_model: equidistant", "distortion_model: fov", "cam0: key 'distortion_model'"},
      {"coefficients", "camchain-imucam.yaml", "[-0.0121, 0.0042, -0.0015, 0.0002]", "[-0.0121, 0.0042, -0.0015]", "cam0: key 'distortion_coeffs' needs 4"},
      {"intrinsics", "camchain-imucam.yaml", "[340.0, 340.0, 319.5, 239.5]", "[0.0, 340.0, 319.5, 239.5]", "cam0: key 'intrinsics'"},
      {"resolution", "camchain-imucam.yaml", "[640, 480]", "[-640, 480]", "cam0: key 'resolution'"},
      {"not rigid", "camchain-imucam.yaml", "[0.0, -1.0, 0.0, 0.0]", "[0.0, -2.0, 0.0, 0.0]", "cam0: key 'T_cam_imu' is not a rigid"},
      {"stereo extrinsic", "camchain-imucam.yaml", "-0.093969262078591]", "-0.083969262078591]", "key 'T_cn_cnm1' disagrees"},
      {"time shift", "camchain-imucam.yaml", "timeshift_cam_imu: 0.0", "timeshift_cam_imu: 0.5", "cam0: key 'timeshift_cam_imu' must be finite, at most 0.1 s"},
      {"time shifts differ", "camchain-imucam.yaml", "timeshift_cam_imu: 0.0", "timeshift_cam_imu: 0.002", "cam1: key 'timeshift_cam_imu' differs from cam0's"},
      {"no cam1", "camchain-imucam.yaml", "cam1:", "camX:", "key 'cam1' missing"},
      {"imu rate", "imu.yaml", "update_rate: 1000.0", "update_rate: -1000.0", "imu0: key 'update_rate'"},
      {"imu noise", "imu.yaml", "gyroscope_noise_density: 0.00008", "gyroscope_noise_density: nan", "key 'gyroscope_noise_density'"},
      {"yaml", "imu.yaml", "imu0:", "imu0: [", "imu.yaml:"},
      {"camera not a mapping", "camchain-imucam.yaml", "cam0:\n", "cam0: 5\ncamZ:\n", "key 'cam0': expected a mapping"},
      {"matrix row not a list", "camchain-imucam.yaml", "    - [0.0, -1.0, 0.0, 0.0]", "    - {a: 1}", "cam0: key 'T_cam_imu' has the wrong type"},
  };
  int i = 0;
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const fs::path dir = mutated(d.path / std::to_string(i++), "xr_headset", c.file, c.from, c.to);
    try {
      read_kalibr_rig(dir);
      FAIL("no error");
    } catch (const InputError& e) {
      const std::string what = e.what();
      CHECK_MESSAGE(what.find((dir / c.file).string()) != std::string::npos, what);
      CHECK_MESSAGE(what.find(c.want) != std::string::npos, what);
      CHECK(what.find('\n') == std::string::npos);
    }
  }
  // Control: the unchanged copy reads.
  const fs::path same = mutated(d.path / "same", "xr_headset", "imu.yaml", "imu0:", "imu0:");
  CHECK_NOTHROW(read_kalibr_rig(same));
  // Cameras that look apart see nothing in common.
  Rig r = read_kalibr_rig(kRigs / "xr_headset");
  CHECK(cameras_overlap(r.cam0, r.cam1));
  r.cam1.T_B_C = r.cam1.T_B_C * Pose(Eigen::AngleAxisd(M_PI, Vec3::UnitY()).toRotationMatrix(), Vec3::Zero());
  CHECK_FALSE(cameras_overlap(r.cam0, r.cam1));
  CHECK_THROWS_WITH_AS(read_kalibr_rig(d.path / "none"), doctest::Contains("rig folder not found"),
                       InputError);
}

TEST_CASE("rig: the head frame of a rig looks forward and level") {
  // EuRoC's cameras are within 2 degrees of the body axes that R_level assumes.
  const Mat3 Re = sim::R_level_of(euroc_cam0(), euroc_cam1());
  CHECK(Eigen::AngleAxisd(Re * sim::R_level().transpose()).angle() < 2.0 * M_PI / 180.0);
  // Exactly along those axes it is R_level.
  CameraCalib a = euroc_cam0(), b = euroc_cam1();
  a.T_B_C.q = b.T_B_C.q = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  CHECK((sim::R_level_of(a, b) - sim::R_level()).norm() < 1e-12);
  // The headset's IMU is mounted otherwise (y up, z backward): at the walk's rest its cameras'
  // mean axis is horizontal along the walk's initial heading, and image-down points down.
  const Rig rig = read_kalibr_rig(kRigs / "xr_headset");
  sim::SimulateConfig cfg;
  cfg.duration_s = 4.0;
  cfg.rig = (kRigs / "xr_headset").string();
  cfg.rig_calib = rig;
  cfg.imu.rate_hz = 1000.0;
  const auto with_rig = sim::make_trajectory(cfg);
  sim::SimulateConfig plain;
  plain.duration_s = 4.0;
  const auto without = sim::make_trajectory(plain);
  for (double t : {0.5, 2.0, 3.5}) {
    const TimeNs tn = s_to_ns(t);
    const sim::Kinematics k = with_rig->at(tn), k0 = without->at(tn);
    const Mat3 R = k.T_W_B.q.toRotationMatrix();
    const Vec3 axis = R * (rig.cam0.T_B_C.q * Vec3::UnitZ() + rig.cam1.T_B_C.q * Vec3::UnitZ()).normalized();
    // EuRoC's head forward at the same time is its body z.
    const Vec3 fwd = k0.T_W_B.q * Vec3::UnitZ();
    CHECK((k.T_W_B.p - k0.T_W_B.p).norm() == 0.0);
    CHECK(std::acos(std::clamp(axis.dot(fwd), -1.0, 1.0)) < 2.0 * M_PI / 180.0);
    // The same angular rate, in the rig's body frame.
    CHECK((k.T_W_B.q * k.omega_B - k0.T_W_B.q * k0.omega_B).norm() < 1e-12);
    const Vec3 down = R * (rig.cam0.T_B_C.q * Vec3::UnitY());
    CHECK(down.z() < -0.9);
  }
}

TEST_CASE("rig: a simulated sequence carries the rig and the rig's IMU") {
  const Json j = {{"duration_s", 1.0}, {"rig", (kRigs / "xr_headset").string()}};
  const sim::SimulateConfig cfg = sim::parse_simulate_config(j, "t.json");
  REQUIRE(cfg.rig_calib);
  CHECK(cfg.imu.rate_hz == 1000.0);
  const Sequence seq = sim::simulate_sequence(cfg);
  CHECK(seq.imu.size() == 1001);
  CHECK(seq.cam0.t_ns.size() == 21);
  CHECK(seq.cam0.calib.model.model() == DistortionModel::kEquidistant);
  CHECK(seq.imu_calib.noise.gyro_noise_density == 0.00008);
  // The effective config names the rig and parses back to the same one.
  const Json back = to_json(cfg);
  CHECK(back["rig"] == (kRigs / "xr_headset").string());
  CHECK(sim::parse_simulate_config(back, "back").imu.rate_hz == 1000.0);
  // The default config has no rig key (its bytes stay as before).
  const sim::SimulateConfig def;
  CHECK_FALSE(to_json(def).contains("rig"));
  // An "imu" block that contradicts the rig is refused, naming the key.
  Json bad = j;
  bad["imu"] = {{"rate_hz", 200.0}};
  CHECK_THROWS_WITH_AS(sim::parse_simulate_config(bad, "t.json"), doctest::Contains("imu.rate_hz"),
                       InputError);
  // A rig relative to the config file's folder.
  const Json rel = {{"duration_s", 1.0}, {"rig", "xr_headset"}};
  CHECK(sim::parse_simulate_config(rel, "t.json", kRigs).rig_calib->imu.rate_hz == 1000.0);
}

#ifdef VIFAULT_BIN
TEST_CASE("vifault simulate --rig: writes the rig's sensor.yaml; a bad rig exits 2, writing nothing") {
  test::TempDir d("rig_cli");
  const fs::path out = d.path / "seq";
  test::CliOptions opt;
  opt.merge = true;
  test::CliResult r = test::run_cli(VIFAULT_BIN, "simulate --rig '" + (kRigs / "xr_headset").string() +
                                                     "' --duration 0.5 --no-images --out '" +
                                                     out.string() + "'", opt);
  REQUIRE_MESSAGE(r.rc == 0, r.out);
  const Sequence seq = read_euroc(out);
  CHECK(seq.imu_calib.rate_hz == 1000.0);
  CHECK(seq.cam1.calib.model.model() == DistortionModel::kEquidistant);
  CHECK(seq.cam1.calib.model.intrinsics() == Vec4(340.0, 340.0, 319.5, 239.5));
  const fs::path bad = mutated(d.path / "bad", "xr_headset", "camchain-imucam.yaml",
                               "distortion_model: equidistant", "distortion_model: fov");
  r = test::run_cli(VIFAULT_BIN, "simulate --rig '" + bad.string() + "' --duration 0.5 --out '" +
                                     (d.path / "o2").string() + "'", opt);
  CHECK(r.rc == 2);
  CHECK(r.out.find("distortion_model") != std::string::npos);
  CHECK_FALSE(fs::exists(d.path / "o2"));
}
#endif

TEST_CASE("any rates: a 30 Hz camera with a 1 kHz IMU, times between samples, truth at each") {
  const Json j = {{"duration_s", 2.0},
                  {"rig", (kRigs / "xr_headset").string()},
                  {"camera", {{"rate_hz", 30.0}}}};
  const sim::SimulateConfig cfg = sim::parse_simulate_config(j, "t.json");
  CHECK_FALSE(sim::camera_on_imu_times(cfg));
  const Sequence seq = sim::simulate_sequence(cfg);
  REQUIRE(seq.cam0.t_ns.size() == 61);  // 0, 1/30, ..., 2 s
  const TimeNs t0 = seq.imu.front().t_ns;
  CHECK(seq.cam0.t_ns[1] - t0 == 33333333);
  CHECK(seq.cam0.t_ns[2] - t0 == 66666667);
  CHECK(seq.cam0.t_ns.back() - t0 == 2000000000);
  CHECK(seq.imu.size() == 2001);
  // A ground-truth row at every camera time, the rows still in order, and at a camera time
  // between samples the exact pose of the trajectory.
  const auto traj = sim::make_trajectory(cfg);
  std::size_t between = 0;
  for (TimeNs t : seq.cam0.t_ns) {
    const auto it = std::lower_bound(seq.groundtruth.begin(), seq.groundtruth.end(), t,
                                     [](const GroundTruthState& g, TimeNs x) { return g.t_ns < x; });
    REQUIRE(it != seq.groundtruth.end());
    CHECK(it->t_ns == t);
    if ((t - t0) % 1000000 != 0) {
      ++between;
      const sim::Kinematics k = traj->at(traj->t_begin_ns() + (t - t0));
      CHECK((it->T_W_B.p - k.T_W_B.p).norm() == 0.0);
    }
  }
  CHECK(between == 40);  // two of every three frames fall between IMU samples
  CHECK(seq.groundtruth.size() == 2001 + 40);
  for (std::size_t i = 1; i < seq.groundtruth.size(); ++i)
    REQUIRE(seq.groundtruth[i].t_ns > seq.groundtruth[i - 1].t_ns);
  // Rates that divide keep the camera on IMU times and the truth at the IMU's rows only.
  const sim::SimulateConfig def;
  CHECK(sim::camera_on_imu_times(def));
  const Json j20 = {{"duration_s", 2.0}, {"rig", (kRigs / "xr_headset").string()}};
  const Sequence s20 = sim::simulate_sequence(sim::parse_simulate_config(j20, "t.json"));
  CHECK(s20.groundtruth.size() == 2001);
  CHECK(s20.cam0.t_ns[1] - t0 == 50000000);
}

TEST_CASE("rig: a camera-IMU time shift: camera times stay IMU times in memory, the written "
          "stamps are on the camera clock, and read back as IMU times") {
  test::TempDir d("rig_shift");
  const fs::path rig = d.path / "rig";
  mutated(rig, "xr_headset", "camchain-imucam.yaml", "timeshift_cam_imu: 0.0",
          "timeshift_cam_imu: -0.0125");
  std::string text = slurp(rig / "camchain-imucam.yaml");
  text.replace(text.find("timeshift_cam_imu: 0.0"), 22, "timeshift_cam_imu: -0.0125");
  spit(rig / "camchain-imucam.yaml", text);
  const sim::SimulateConfig cfg =
      sim::parse_simulate_config({{"duration_s", 1.0}, {"rig", rig.string()}}, "t.json");
  CHECK(cfg.rig_calib->cam1.timeshift_cam_imu_s == -0.0125);
  const Sequence seq = sim::simulate_sequence(cfg);
  REQUIRE(seq.cam0.t_ns.size() == 21);
  CHECK(seq.cam0.t_ns.front() == seq.imu.front().t_ns);  // exposed at IMU times
  CHECK(seq.cam0.filenames.front() == std::to_string(seq.imu.front().t_ns + 12'500'000) + ".png");
  sim::write_sequence(d.path / "seq", seq, cfg, {});
  const std::string csv = slurp(d.path / "seq" / "mav0" / "cam0" / "data.csv");
  CHECK(csv.find("\n" + std::to_string(seq.imu.front().t_ns + 12'500'000) + ",") !=
        std::string::npos);
  const Sequence back = read_euroc(d.path / "seq");
  CHECK(back.cam0.t_ns == seq.cam0.t_ns);
  CHECK(back.cam1.t_ns == seq.cam1.t_ns);
  CHECK(back.cam0.calib.timeshift_cam_imu_s == -0.0125);
  // A shift beyond 0.1 s in a sensor.yaml is an error naming the file and the key.
  const fs::path y = d.path / "seq" / "mav0" / "cam1" / "sensor.yaml";
  std::string yaml = slurp(y);
  yaml.replace(yaml.find("timeshift_cam_imu: -0.0125"), 26, "timeshift_cam_imu: .nan");
  spit(y, yaml);
  CHECK_THROWS_WITH_AS(read_euroc(d.path / "seq"),
                       doctest::Contains("cam1/sensor.yaml: key 'timeshift_cam_imu' must be finite"),
                       InputError);
  // Without a shift, sensor.yaml has no such key (EuRoC's files do not).
  sim::SimulateConfig def;
  def.duration_s = 1.0;
  const Sequence plain = sim::simulate_sequence(def);
  sim::write_sequence(d.path / "plain", plain, def, {});
  CHECK(slurp(d.path / "plain" / "mav0" / "cam0" / "sensor.yaml").find("timeshift") ==
        std::string::npos);
}
