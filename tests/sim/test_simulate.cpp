// Sequence simulation: config parsing and errors, determinism, write/read round trip,
// vifault.json, the image callback, and the `vifault simulate` command.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_util.hpp"
#include "sequence_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;
using namespace vifault::sim;
namespace fs = std::filesystem;
using vifault::test::TempDir;

namespace {

/// Every file under dir (relative path -> bytes).
std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = read_text_file(e.path());
  return m;
}

std::string error_of(const Json& j) {
  try {
    parse_simulate_config(j, "cfg.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("default config: 60 s, 200 Hz IMU, 20 Hz cameras on IMU times, EuRoC epoch") {
  const SimulateConfig c;
  CHECK(imu_sample_count(c) == 12001);
  CHECK(camera_decimation(c) == 10);
  const Sequence s = simulate_sequence(test::short_config(2.0, 42, 3.0));
  REQUIRE(s.imu.size() == 401);
  REQUIRE(s.groundtruth.size() == 401);
  REQUIRE(s.cam0.t_ns.size() == 41);
  CHECK(s.imu.front().t_ns == kDefaultStartTimeNs);
  CHECK(s.imu[1].t_ns - s.imu[0].t_ns == 5'000'000);
  for (std::size_t i = 0; i < s.cam0.t_ns.size(); ++i) {
    CHECK(s.cam0.t_ns[i] == s.imu[10 * i].t_ns);
    CHECK(s.cam1.t_ns[i] == s.cam0.t_ns[i]);
    CHECK(s.cam0.filenames[i] == std::to_string(s.cam0.t_ns[i]) + ".png");
  }
  CHECK_FALSE(s.has_images);
  CHECK(s.imu_calib.noise.gyro_noise_density == 1.6968e-4);
  CHECK(s.cam0.calib.model.width() == 752);
}

TEST_CASE("config: to_json round-trips, defaults fill missing keys") {
  SimulateConfig c;
  c.duration_s = 12.5;
  c.seed = 99;
  c.trajectory.type = "circle";
  c.imu.gyro.scale = Vec3(1e-3, 0, 0);
  c.render = Json{{"anything", {1, 2, 3}}};
  const SimulateConfig d = parse_simulate_config(to_json(c), "rt");
  CHECK(to_json(d).dump() == to_json(c).dump());
  CHECK(d.render["anything"][2] == 3);
  const SimulateConfig e = parse_simulate_config(Json::object(), "empty");
  CHECK(to_json(e).dump() == to_json(SimulateConfig()).dump());
}

TEST_CASE("configs/simulate_default.json is the built-in default") {
  const fs::path f = fs::path(VIFAULT_SOURCE_DIR) / "configs" / "simulate_default.json";
  REQUIRE(fs::exists(f));
  CHECK(to_json(load_simulate_config(f)).dump() == to_json(SimulateConfig()).dump());
}

TEST_CASE("config errors name the key") {
  CHECK(error_of(Json{{"durration_s", 3}}).find("'durration_s': unknown key") !=
        std::string::npos);
  CHECK(error_of(Json{{"imu", {{"rate_hz", "fast"}}}}).find("'imu.rate_hz'") !=
        std::string::npos);
  CHECK(error_of(Json{{"imu", {{"rate_hz", -200}}}}).find("'imu.rate_hz'") !=
        std::string::npos);
  CHECK(error_of(Json{{"camera", {{"rate_hz", 300}}}}).find("'camera.rate_hz' must not exceed") !=
        std::string::npos);
  CHECK(error_of(Json{{"trajectory", {{"type", "spiral"}}}}).find("'trajectory.type'") !=
        std::string::npos);
  CHECK(error_of(Json{{"trajectory", {{"box_min_m", {1, 2}}}}}).find("'trajectory.box_min_m'") !=
        std::string::npos);
  CHECK(error_of(Json{{"trajectory", {{"xr_walk", {{"rest_s", 1.0}}}}}})
            .find("'trajectory.xr_walk.rest_s'") != std::string::npos);
  CHECK(error_of(Json{{"imu", {{"noise", {{"gyro_noise_density", -1.0}}}}}})
            .find("'imu.noise.gyro_noise_density'") != std::string::npos);
  CHECK(error_of(Json{{"seed", -3}}).find("'seed'") != std::string::npos);
  CHECK(error_of(Json{{"render", 5}}).find("'render'") != std::string::npos);
  CHECK(error_of(Json{{"trajectory", {{"type", "file"}}}}).find("'trajectory.file'") !=
        std::string::npos);
  // NaN is not JSON: the parser reports file:line:col.
  TempDir d("simcfg");
  write_text_file(d.path / "nan.json", "{\n  \"duration_s\": NaN\n}\n");
  try {
    load_simulate_config(d.path / "nan.json");
    FAIL("NaN accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("nan.json:2:") != std::string::npos);
  }
}

TEST_CASE("trajectory file errors name the file") {
  TempDir d("simtraj");
  auto cfg_for = [&](const fs::path& f) {
    SimulateConfig c = test::short_config(5.0, 42, 3.0);
    c.trajectory.type = "file";
    c.trajectory.file = f.string();
    return c;
  };
  auto msg = [&](const SimulateConfig& c) -> std::string {
    try {
      make_trajectory(c);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  CHECK(msg(cfg_for(d.path / "missing.csv")).find("missing.csv") != std::string::npos);
  // A truncated EuRoC CSV (last row cut mid-way).
  std::string csv = "#time(ns),px,py,pz,qw,qx,qy,qz\n";
  for (int i = 0; i < 200; ++i)
    csv += std::to_string(1000000000LL + i * 50000000LL) + ",0.1,0.2,1.5,1,0,0,0\n";
  write_text_file(d.path / "trunc.csv", csv + "2000000000000,0.1,0.2");
  const std::string m1 = msg(cfg_for(d.path / "trunc.csv"));
  CHECK(m1.find("trunc.csv") != std::string::npos);
  write_text_file(d.path / "nan.csv", csv + "2000000000000,nan,0.2,1.5,1,0,0,0\n");
  const std::string m2 = msg(cfg_for(d.path / "nan.csv"));
  CHECK(m2.find("nan.csv") != std::string::npos);
  // 200 poses at 20 Hz = 9.95 s: a 60 s simulation does not fit.
  SimulateConfig longer = cfg_for(d.path / "ok.csv");
  write_text_file(d.path / "ok.csv", csv);
  longer.duration_s = 60.0;
  CHECK(msg(longer).find("duration_s") != std::string::npos);
  longer.duration_s = 9.0;
  CHECK(msg(longer).empty());
  MESSAGE("truncated: " << m1 << "\nNaN: " << m2);
}

TEST_CASE("same seed: byte-identical files; another seed changes only the noise") {
  TempDir d("simdet");
  const SimulateConfig c = test::short_config(5.0, 42, 3.0);
  SimulateConfig c2 = c;
  c2.seed = c.seed + 1;
  for (const auto& [name, cfg] : {std::pair{"a", c}, std::pair{"b", c}, std::pair{"c", c2}}) {
    fs::create_directories(d.path / name);
    write_sequence(d.path / name, simulate_sequence(cfg), cfg);
  }
  const auto a = files_of(d.path / "a"), b = files_of(d.path / "b"), cc = files_of(d.path / "c");
  CHECK(a.size() >= 9);
  CHECK(a == b);
  CHECK(a.at("mav0/imu0/data.csv") != cc.at("mav0/imu0/data.csv"));
  CHECK(a.at("mav0/cam0/data.csv") == cc.at("mav0/cam0/data.csv"));
  // Ground truth: poses and velocities identical (trajectory has its own seed), biases differ.
  const Sequence sa = read_euroc(d.path / "a"), sc = read_euroc(d.path / "c");
  REQUIRE(sa.groundtruth.size() == sc.groundtruth.size());
  bool same_motion = true, same_bias = true;
  for (std::size_t k = 0; k < sa.groundtruth.size(); ++k) {
    same_motion = same_motion && sa.groundtruth[k].T_W_B.p == sc.groundtruth[k].T_W_B.p &&
                  sa.groundtruth[k].T_W_B.q.coeffs() == sc.groundtruth[k].T_W_B.q.coeffs() &&
                  sa.groundtruth[k].v_W_B == sc.groundtruth[k].v_W_B;
    same_bias = same_bias && sa.groundtruth[k].bg == sc.groundtruth[k].bg;
  }
  CHECK(same_motion);
  CHECK_FALSE(same_bias);
  // A different trajectory seed moves the person differently.
  SimulateConfig c3 = c;
  c3.trajectory.seed = 8;
  CHECK(simulate_sequence(c3).groundtruth.back().T_W_B.p !=
        simulate_sequence(c).groundtruth.back().T_W_B.p);
}

TEST_CASE("write then read: values round-trip, vifault.json describes the sequence") {
  TempDir d("simrt");
  const SimulateConfig c = test::short_config(3.0, 42, 3.0);
  const Sequence s = simulate_sequence(c);
  write_sequence(d.path, s, c);
  const Sequence r = read_euroc(d.path);
  CHECK_FALSE(r.has_images);
  REQUIRE(r.imu.size() == s.imu.size());
  REQUIRE(r.groundtruth.size() == s.groundtruth.size());
  REQUIRE(r.cam0.t_ns == s.cam0.t_ns);
  double e_imu = 0, e_p = 0, e_q = 0, e_v = 0, e_b = 0;
  for (std::size_t k = 0; k < s.imu.size(); ++k) {
    CHECK(r.imu[k].t_ns == s.imu[k].t_ns);
    e_imu = std::max({e_imu, (r.imu[k].omega_B - s.imu[k].omega_B).norm(),
                      (r.imu[k].a_B - s.imu[k].a_B).norm()});
    const auto &g = s.groundtruth[k], &h = r.groundtruth[k];
    e_p = std::max(e_p, (g.T_W_B.p - h.T_W_B.p).norm());
    e_q = std::max(e_q, rotation_angle(g.T_W_B.q, h.T_W_B.q));
    e_v = std::max(e_v, (g.v_W_B - h.v_W_B).norm());
    e_b = std::max({e_b, (g.bg - h.bg).norm(), (g.ba - h.ba).norm()});
  }
  MESSAGE("round trip max errors: imu " << e_imu << " p " << e_p << " q " << e_q << " v " << e_v
                                        << " b " << e_b);
  CHECK(e_imu < 1e-9);
  CHECK(e_p < 1e-9);
  CHECK(e_q < 1e-9);
  CHECK(e_v < 1e-9);
  CHECK(e_b < 1e-9);
  CHECK(r.imu_calib.rate_hz == 200.0);
  CHECK(r.imu_calib.noise.accel_random_walk == doctest::Approx(3.0e-3));
  const Json meta = load_json_file(d.path / "vifault.json");
  CHECK(meta["has_images"] == false);
  CHECK(meta["seed"] == c.seed);
  CHECK(meta["trajectory_seed"] == c.trajectory.seed);
  CHECK(meta["generator_version"] == kSimGeneratorVersion);
  CHECK(meta["config"].dump() == to_json(c).dump());
  CHECK(meta["content_hash"]["value"] == content_hash(d.path));
  CHECK(fs::is_empty(d.path / "mav0" / "cam0" / "data"));
  // The hash sees any change to the CSVs.
  const std::string h0 = content_hash(d.path);
  std::ofstream(d.path / "mav0" / "imu0" / "data.csv", std::ios::app) << "\n";
  CHECK(content_hash(d.path) != h0);
}

TEST_CASE("image callback: PNGs at every camera time, has_images true") {
  TempDir d("simimg");
  const SimulateConfig c = test::short_config(0.5, 42, 3.0);
  const Sequence s = simulate_sequence(c);
  std::vector<std::size_t> seen;
  WriteOptions wo;
  wo.images = [&](std::size_t i, TimeNs t, const Pose& T_W_B, StereoFrame& f) {
    CHECK(t == s.cam0.t_ns[i]);
    CHECK((T_W_B.p - s.groundtruth[10 * i].T_W_B.p).norm() == 0.0);
    seen.push_back(i);
    f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(static_cast<double>(i)));
    f.right = cv::Mat(480, 752, CV_8UC1, cv::Scalar(200.0));
  };
  write_sequence(d.path, s, c, wo);
  REQUIRE(seen.size() == s.cam0.t_ns.size());
  const Sequence r = read_euroc(d.path);
  CHECK(r.has_images);
  const cv::Mat im = r.load_image(0, 3);
  CHECK(im.at<unsigned char>(100, 100) == 3);
  CHECK(r.load_image(1, 3).at<unsigned char>(0, 0) == 200);
  // A wrong-sized image is refused.
  wo.images = [](std::size_t, TimeNs, const Pose&, StereoFrame& f) {
    f.left = cv::Mat(10, 10, CV_8UC1);
    f.right = f.left;
  };
  TempDir d2("simimg2");
  CHECK_THROWS_AS(write_sequence(d2.path, s, c, wo), RuntimeFailure);
}

TEST_CASE("image callback with depth maps: 16-bit PNGs and data.csv in mav0/depthN, has_depth") {
  TempDir d("simdepth");
  const SimulateConfig c = test::short_config(0.5, 42, 3.0);
  const Sequence s = simulate_sequence(c);
  WriteOptions wo;
  std::size_t progress_calls = 0;
  wo.progress = [&](std::size_t done, std::size_t total) {
    CHECK(done == progress_calls + 1);  // in order, from the writer thread
    CHECK(total == s.cam0.t_ns.size());
    ++progress_calls;
  };
  wo.images = [](std::size_t i, TimeNs, const Pose&, StereoFrame& f) {
    f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(10.0));
    f.right = f.left.clone();
    f.depth0 = cv::Mat(480, 752, CV_16UC1, cv::Scalar(static_cast<double>(1000 + i)));
    f.depth1 = cv::Mat(480, 752, CV_16UC1, cv::Scalar(40000.0));
  };
  write_sequence(d.path, s, c, wo);
  CHECK(progress_calls == s.cam0.t_ns.size());
  CHECK(load_json_file(d.path / "vifault.json")["has_depth"] == true);
  const std::string csv = read_text_file(d.path / "mav0/depth0/data.csv");
  CHECK(csv == read_text_file(d.path / "mav0/cam0/data.csv"));
  CHECK(read_text_file(d.path / "mav0/depth1/data.csv") == read_text_file(d.path / "mav0/cam1/data.csv"));
  const cv::Mat d3 = cv::imread((d.path / "mav0/depth0/data" / s.cam0.filenames[3]).string(), cv::IMREAD_UNCHANGED);
  REQUIRE(d3.type() == CV_16UC1);
  CHECK(d3.at<std::uint16_t>(240, 376) == 1003);
  const cv::Mat e3 = cv::imread((d.path / "mav0/depth1/data" / s.cam1.filenames[3]).string(), cv::IMREAD_UNCHANGED);
  CHECK(e3.at<std::uint16_t>(0, 0) == 40000);

  // Depth on some frames only, or of the wrong type, is refused.
  wo.progress = {};
  wo.images = [](std::size_t i, TimeNs, const Pose&, StereoFrame& f) {
    f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(10.0));
    f.right = f.left;
    if (i == 0) f.depth0 = f.depth1 = cv::Mat(480, 752, CV_16UC1, cv::Scalar(5.0));
  };
  TempDir d2("simdepth2");
  CHECK_THROWS_AS(write_sequence(d2.path, s, c, wo), RuntimeFailure);
  wo.images = [](std::size_t, TimeNs, const Pose&, StereoFrame& f) {
    f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(10.0));
    f.right = f.left;
    f.depth0 = f.depth1 = cv::Mat(480, 752, CV_32FC1, cv::Scalar(1.0));
  };
  TempDir d3d("simdepth3");
  CHECK_THROWS_AS(write_sequence(d3d.path, s, c, wo), RuntimeFailure);
  // A failing image source stops the writer and propagates.
  wo.images = [](std::size_t i, TimeNs, const Pose&, StereoFrame& f) {
    if (i == 4) throw RuntimeFailure("render failed at frame 4");
    f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(10.0));
    f.right = f.left;
  };
  TempDir d4("simdepth4");
  CHECK_THROWS_WITH_AS(write_sequence(d4.path, s, c, wo), "render failed at frame 4", RuntimeFailure);
}

#ifdef VIFAULT_BIN
namespace {
// The exit status; stdout and stderr together in *output.
int run_cli(const std::string& args, std::string* output = nullptr) {
  test::CliOptions opt;
  opt.merge = true;
  const test::CliResult r = test::run_cli(VIFAULT_BIN, args, opt);
  if (output) *output = r.out;
  return r.rc;
}
}  // namespace

TEST_CASE("vifault simulate: writes a sequence, refuses an existing one, exits 2 on bad input") {
  TempDir d("simcli");
  const fs::path out = d.path / "seq";
  std::string log;
  CHECK(run_cli("simulate --duration 3 --seed 5 --no-images --out '" + out.string() + "'", &log) ==
        0);
  INFO(log);
  REQUIRE(fs::exists(out / "vifault.json"));
  const Sequence s = read_euroc(out);
  CHECK(s.imu.size() == 601);
  CHECK_FALSE(s.has_images);
  const Json meta = load_json_file(out / "vifault.json");
  CHECK(meta["seed"] == 5);
  CHECK(meta["config"]["duration_s"] == 3.0);
  CHECK(fs::exists(out / "simulate_config.json"));
  // The effective config reproduces the run.
  const fs::path out2 = d.path / "seq2";
  CHECK(run_cli("simulate --config '" + (out / "simulate_config.json").string() + "' --out '" +
                out2.string() + "'") == 0);
  CHECK(read_text_file(out / "mav0/imu0/data.csv") == read_text_file(out2 / "mav0/imu0/data.csv"));

  // An existing folder is refused without --force, replaced with it.
  CHECK(run_cli("simulate --duration 1 --out '" + out.string() + "'", &log) == 2);
  CHECK(load_json_file(out / "vifault.json")["seed"] == 5);
  CHECK(run_cli("simulate --duration 1 --force --out '" + out.string() + "'") == 0);
  CHECK(read_euroc(out).imu.size() == 201);

  // --depth renders depth maps beside the images (OSMesa): 16-bit millimetres, the room is
  // closed so every pixel sees a surface between 0.1 m and 30 m.
  const fs::path outd = d.path / "seqd";
  CHECK(run_cli("simulate --duration 0.2 --depth --out '" + outd.string() + "'", &log) == 0);
  {
    INFO(log);
    REQUIRE(fs::exists(outd / "mav0/depth0/data.csv"));
    const Sequence sd = read_euroc(outd);
    REQUIRE(sd.has_images);
    const cv::Mat z = cv::imread((outd / "mav0/depth1/data" / sd.cam1.filenames[2]).string(),
                                 cv::IMREAD_UNCHANGED);
    REQUIRE(z.type() == CV_16UC1);
    double zmin = 0, zmax = 0;
    cv::minMaxLoc(z, &zmin, &zmax);
    CHECK(zmin >= 100);
    CHECK(zmax <= 30000);
    CHECK(load_json_file(outd / "vifault.json")["has_depth"] == true);
    fs::remove_all(outd);
  }
  CHECK(run_cli("simulate --duration 0.2 --depth --no-images --out '" + outd.string() + "'", &log) == 2);
  CHECK(log.find("--depth") != std::string::npos);
  CHECK_FALSE(fs::exists(outd));

  // Bad inputs: exit 2, a message naming the key or file, nothing written.
  write_text_file(d.path / "bad_key.json", "{\"imu\": {\"rate\": 100}}");
  write_text_file(d.path / "bad_type.json", "{\"duration_s\": \"long\"}");
  write_text_file(d.path / "neg_rate.json", "{\"imu\": {\"rate_hz\": -1}}");
  write_text_file(d.path / "nan.json", "{\"duration_s\": NaN}");
  write_text_file(d.path / "trunc.csv", "#time(ns),px,py,pz,qw,qx,qy,qz\n1000,0,0,1");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"--config '" + (d.path / "bad_key.json").string() + "'", "imu.rate"},
      {"--config '" + (d.path / "bad_type.json").string() + "'", "duration_s"},
      {"--config '" + (d.path / "neg_rate.json").string() + "'", "imu.rate_hz"},
      {"--config '" + (d.path / "nan.json").string() + "'", "nan.json:1:"},
      {"--config '" + (d.path / "none.json").string() + "'", "none.json"},
      {"--trajectory '" + (d.path / "none.csv").string() + "'", "none.csv"},
      {"--trajectory '" + (d.path / "trunc.csv").string() + "'", "trunc.csv"},
      {"--duration -4", "--duration"},
  };
  for (const auto& item : bad) {
    const std::string& args = item.first;  // (not a structured binding: INFO captures it)
    const std::string& what = item.second;
    const fs::path o = d.path / "bad_out";
    const int rc = run_cli("simulate " + args + " --out '" + o.string() + "'", &log);
    INFO(args << " -> " << log);
    CHECK(rc == 2);
    CHECK(log.find("vifault: error:") != std::string::npos);
    CHECK(log.find(what) != std::string::npos);
    CHECK_FALSE(fs::exists(o));
  }
  // Nothing but the two good sequences and the inputs was left behind (no temporary folders).
  int dirs = 0;
  for (const auto& e : fs::directory_iterator(d.path)) dirs += e.is_directory();
  CHECK(dirs == 2);
}
#endif
