#include <doctest/doctest.h>

#include <fstream>

#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"

using namespace vifault;
namespace fs = std::filesystem;

namespace {
Sequence make_sequence() {
  Sequence s;
  s.cam0.calib = euroc_cam0();
  s.cam1.calib = euroc_cam1();
  Rng r(5);
  for (int i = 0; i < 400; ++i) {
    const TimeNs t = 1000000000LL + i * 5000000LL;
    s.imu.push_back({t, Vec3(r.gaussian(), r.gaussian(), r.gaussian()),
                     Vec3(r.gaussian(), r.gaussian(), 9.81 + r.gaussian())});
    GroundTruthState g;
    g.t_ns = t;
    g.T_W_B = Pose(quat_exp(Vec3(r.gaussian(), r.gaussian(), r.gaussian()) * 0.3),
                   Vec3(r.gaussian(), r.gaussian(), r.gaussian()));
    g.v_W_B = Vec3(r.gaussian(), 0.1, 0.2);
    g.bg = Vec3(1e-3, -2e-3, 3e-4);
    g.ba = Vec3(0.01, 0.02, -0.03);
    s.groundtruth.push_back(g);
    if (i % 10 == 0) {
      for (auto* c : {&s.cam0, &s.cam1}) {
        c->t_ns.push_back(t);
        c->filenames.push_back(std::to_string(t) + ".png");
      }
    }
  }
  return s;
}
}  // namespace

TEST_CASE("EuRoC write then read returns the same values exactly") {
  test::TempDir d;
  const Sequence s = make_sequence();
  write_euroc_metadata(d.path, s);
  const Sequence r = read_euroc(d.path);
  REQUIRE(r.imu.size() == s.imu.size());
  for (std::size_t i = 0; i < s.imu.size(); ++i) {
    CHECK(r.imu[i].t_ns == s.imu[i].t_ns);
    CHECK(r.imu[i].omega_B == s.imu[i].omega_B);
    CHECK(r.imu[i].a_B == s.imu[i].a_B);
  }
  REQUIRE(r.groundtruth.size() == s.groundtruth.size());
  for (std::size_t i = 0; i < s.groundtruth.size(); ++i) {
    CHECK(r.groundtruth[i].T_W_B.p == s.groundtruth[i].T_W_B.p);
    CHECK(r.groundtruth[i].T_W_B.q.coeffs().isApprox(s.groundtruth[i].T_W_B.q.coeffs(), 1e-15));
    CHECK(r.groundtruth[i].v_W_B == s.groundtruth[i].v_W_B);
    CHECK(r.groundtruth[i].ba == s.groundtruth[i].ba);
  }
  CHECK(r.cam0.t_ns == s.cam0.t_ns);
  CHECK(r.cam1.filenames == s.cam1.filenames);
  CHECK(r.cam0.calib.model.intrinsics() == s.cam0.calib.model.intrinsics());
  CHECK(r.cam1.calib.model.distortion() == s.cam1.calib.model.distortion());
  CHECK((r.cam1.calib.T_B_C.p - s.cam1.calib.T_B_C.p).norm() < 1e-15);
  CHECK(r.imu_calib.noise.accel_random_walk == s.imu_calib.noise.accel_random_walk);
}

TEST_CASE("EuRoC exact header lines are written") {
  test::TempDir d;
  write_euroc_metadata(d.path, make_sequence());
  std::ifstream imu(d.path / "mav0/imu0/data.csv");
  std::string line;
  std::getline(imu, line);
  CHECK(line ==
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
        "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]");
  std::ifstream cam(d.path / "mav0/cam0/data.csv");
  std::getline(cam, line);
  CHECK(line == "#timestamp [ns],filename");
  std::ifstream gt(d.path / "mav0/state_groundtruth_estimate0/data.csv");
  std::getline(gt, line);
  CHECK(line.rfind("#timestamp, p_RS_R_x [m], p_RS_R_y [m]", 0) == 0);
}

TEST_CASE("the reader accepts the recorded EuRoC V1_01 ground truth") {
  const auto gt = read_groundtruth_csv(fs::path(VIFAULT_SOURCE_DIR) /
                                       "data/trajectories/euroc_V1_01_easy_gt.csv");
  CHECK(gt.size() == 2895);
  CHECK(gt.front().t_ns == 1403715273262142976LL);
  CHECK(gt.front().T_W_B.p.x() == doctest::Approx(0.878895));
  CHECK(gt.front().T_W_B.q.w() == doctest::Approx(0.069433).epsilon(1e-4));
}

TEST_CASE("malformed CSV rows are reported as file:line") {
  test::TempDir d;
  write_euroc_metadata(d.path, make_sequence());
  const fs::path f = d.path / "mav0/imu0/data.csv";
  std::string text = read_text_file(f);
  auto check_bad = [&](const std::string& bad_row, const std::string& expect) {
    write_text_file(f, text + bad_row + "\n");
    try {
      read_euroc(d.path);
      FAIL("no error for " << bad_row);
    } catch (const InputError& e) {
      const std::string w = e.what();
      CHECK(w.find("data.csv:402") != std::string::npos);
      CHECK(w.find(expect) != std::string::npos);
    }
  };
  check_bad("3000000000,1,2", "expected 7 fields");
  check_bad("3000000000,1,2,3,4,5,nan", "not a finite number");
  check_bad("3000000000,1,2,3,4,5,abc", "not a number");
  check_bad("1000000000,1,2,3,4,5,6", "not after the previous");
}

TEST_CASE("missing folders and files are input errors") {
  test::TempDir d;
  CHECK_THROWS_AS(read_euroc(d.path), InputError);
  write_euroc_metadata(d.path, make_sequence());
  fs::remove(d.path / "mav0/cam1/sensor.yaml");
  CHECK_THROWS_WITH_AS(read_euroc(d.path), doctest::Contains("cam1/sensor.yaml"), InputError);
}

TEST_CASE("TUM round trip, and TUM quaternion order is x y z w") {
  test::TempDir d;
  std::vector<StampedPose> poses;
  for (int i = 0; i < 10; ++i)
    poses.push_back({1403715273262142976LL + i * 50000000LL,
                     Pose(quat_exp(Vec3(0.1 * i, 0.2, -0.3)), Vec3(i, 2.0 * i, 0.5))});
  write_tum(d.path / "t.txt", poses);
  const auto r = read_tum(d.path / "t.txt");
  REQUIRE(r.size() == poses.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    CHECK(r[i].t_ns == poses[i].t_ns);
    CHECK((r[i].T.p - poses[i].T.p).norm() < 1e-8);
    CHECK(rotation_angle(r[i].T.q, poses[i].T.q) < 1e-8);
  }
  // A line with w first (EuRoC order) must not read as the same rotation.
  write_text_file(d.path / "q.txt", "1.0 0 0 0 0.0 0.0 0.7071067811865476 0.7071067811865476\n");
  const auto q = read_tum(d.path / "q.txt");
  CHECK(q[0].T.q.w() == doctest::Approx(0.7071067811865476));
  CHECK(q[0].T.q.z() == doctest::Approx(0.7071067811865476));
  CHECK(q[0].T.q.x() == doctest::Approx(0.0));
}
