// Determinism (same frame -> same bytes, also across llvmpipe thread counts) and backend
// agreement (OSMesa vs EGL surfaceless).
#include <doctest/doctest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

#include "cli_util.hpp"
#include "render/render_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;

namespace {
std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}
}  // namespace

TEST_CASE("the same frame renders to the same bytes; the seed changes only the noise") {
  test::TempDir dir("render_det");
  render::RenderConfig cfg;
  cfg.scene = test::write_box_room(dir.path).string();
  cfg.depth = true;
  render::StereoRenderer r(cfg, euroc_cam0(), euroc_cam1());
  const Pose T_W_B = test::look_pose(Vec3(0.3, -0.2, 1.6), -0.7, 0.2);
  const auto a = r.render(T_W_B, 5, 99);
  const auto other = r.render(test::look_pose(Vec3(0, 0, 1), 1.0, 0.0), 6, 98);
  const auto b = r.render(T_W_B, 5, 99);
  CHECK(same(a.left, b.left));
  CHECK(same(a.right, b.right));
  CHECK(same(a.depth0, b.depth0));
  CHECK(same(a.depth1, b.depth1));
  CHECK_FALSE(same(a.left, other.left));
  const auto c = r.render(T_W_B, 5, 100);
  CHECK_FALSE(same(a.left, c.left));
  // Noise at the configured level: sigma^2 = DN / 20 + 1 at mid grey ~ 2.5-3.5 DN.
  cv::Mat diff;
  cv::subtract(a.left, c.left, diff, cv::noArray(), CV_32F);
  cv::Scalar m, sd;
  cv::meanStdDev(diff, m, sd);
  const double sigma_one = sd[0] / std::sqrt(2.0);
  MESSAGE("noise sigma per image " << sigma_one << " DN at mean " << cv::mean(a.left)[0]);
  CHECK(std::abs(m[0]) < 0.05);
  const double mean_dn = cv::mean(a.left)[0];
  const double expect = std::sqrt(mean_dn / 20.0 + 1.0);
  CHECK(sigma_one == doctest::Approx(expect).epsilon(0.15));
}

TEST_CASE("renders are byte-identical with LP_NUM_THREADS=1 and the default thread count") {
  test::TempDir dir("render_thr");
  const auto scene = test::write_box_room(dir.path);
  const std::string tool = VIFAULT_RENDER_FRAME_TOOL;
  const auto one = dir.path / "one";
  const auto dflt = dir.path / "default";
  const auto four = dir.path / "four";
  // The exit status of the tool rendering the scene into `out` under the environment `env`.
  auto render = [&](const std::string& env, const std::filesystem::path& out) {
    test::CliOptions opt;
    opt.prefix = env + " ";
    return test::run_cli(tool, test::shell_quote(scene.string()) + " " +
                                   test::shell_quote(out.string()),
                         opt)
        .rc;
  };
  REQUIRE(render("env LP_NUM_THREADS=1", one) == 0);
  REQUIRE(render("env -u LP_NUM_THREADS", dflt) == 0);
  REQUIRE(render("env LP_NUM_THREADS=4", four) == 0);
  for (const char* side : {"_left.png", "_right.png"}) {
    const std::string a = file_bytes(one.string() + side);
    CHECK(a.size() > 10000);
    CHECK(a == file_bytes(dflt.string() + side));
    CHECK(a == file_bytes(four.string() + side));
  }
}

TEST_CASE("OSMesa and EGL surfaceless images agree within one grey level on average") {
  std::string egl;
  try {
    egl = render::probe_gl_backend(render::GlBackend::kEgl);
  } catch (const RuntimeFailure& e) {
    VIFAULT_SKIP("EGL cannot make a context here: " << e.what());
  }
  MESSAGE(egl);
  test::TempDir dir("render_egl");
  render::RenderConfig cfg;
  cfg.scene = test::write_box_room(dir.path).string();
  cfg.noise = true;  // same seed, same noise: the comparison still holds
  render::StereoRenderer osmesa(cfg, euroc_cam0(), euroc_cam1());
  cfg.backend = "egl";
  render::StereoRenderer eglr(cfg, euroc_cam0(), euroc_cam1());
  CHECK(eglr.gl_description().find("egl") == 0);
  for (const double yaw : {0.0, 1.5, -2.5}) {
    const Pose T_W_B = test::look_pose(Vec3(0.1, 0.4, 1.3), yaw, 0.1);
    const auto a = osmesa.render(T_W_B, 0, 3);
    const auto b = eglr.render(T_W_B, 0, 3);
    for (int c = 0; c < 2; ++c) {
      const double mad = cv::norm(c ? a.right : a.left, c ? b.right : b.left, cv::NORM_L1) /
                         static_cast<double>(a.left.total());
      MESSAGE("yaw " << yaw << " cam" << c << ": mean |osmesa - egl| = " << mad << " DN");
      CHECK(mad <= 1.0);
    }
  }
}
