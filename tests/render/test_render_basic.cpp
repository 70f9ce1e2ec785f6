// Renderer basics: a context, a rendered image of the box room, errors for bad input.
#include <doctest/doctest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "render/render_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;

TEST_CASE("osmesa renders the textured box room at the camera resolution") {
  test::TempDir dir("render_basic");
  const auto scene = test::write_box_room(dir.path);
  render::RenderConfig cfg;
  cfg.scene = scene.string();
  render::StereoRenderer r(cfg, euroc_cam0(), euroc_cam1());
  MESSAGE(r.gl_description());
  CHECK(r.gl_description().find("osmesa") == 0);
  const auto img = r.render(test::look_pose(Vec3(-0.4, 0.3, 1.5), 0.3, 0.1), 0, 1);
  REQUIRE(img.left.type() == CV_8UC1);
  REQUIRE(img.right.type() == CV_8UC1);
  CHECK(img.left.cols == 752);
  CHECK(img.left.rows == 480);
  CHECK(img.right.size() == img.left.size());
  CHECK(img.depth0.empty());
  cv::Scalar mean, sd;
  cv::meanStdDev(img.left, mean, sd);
  MESSAGE("left mean " << mean[0] << " sd " << sd[0]);
  // Textured walls under ambient 0.35 + one light: mid-grey with strong texture contrast.
  CHECK(mean[0] > 30);
  CHECK(mean[0] < 200);
  CHECK(sd[0] > 20);
  // The room encloses the camera: no pixel is background (0 before noise; noise sigma ~1 DN).
  cv::Mat dark = img.left < 3;
  CHECK(cv::countNonZero(dark) < 50);
  if (const char* keep = std::getenv("VIFAULT_KEEP_RENDER")) {
    cv::imwrite(std::string(keep) + "_left.png", img.left);
    cv::imwrite(std::string(keep) + "_right.png", img.right);
  }
}

TEST_CASE("scene errors are InputError naming the file") {
  test::TempDir dir("render_err");
  CHECK_THROWS_AS(render::load_scene(dir.path / "missing.json"), InputError);
  {
    std::ofstream(dir.path / "bad.obj") << "this is not an obj file\nf 1 2 3 4 5\n";
    std::ofstream(dir.path / "bad.json") << "{\"model\": \"nothere.obj\"}";
    CHECK_THROWS_AS(render::load_scene(dir.path / "bad.json"), InputError);
  }
  {
    test::write_box_room(dir.path);
    std::filesystem::remove(dir.path / "wall.png");
    try {
      render::load_scene(dir.path / "scene.json");
      FAIL("missing texture not detected");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("wall.png") != std::string::npos);
    }
  }
  {
    std::ofstream(dir.path / "typo.json") << "{\"model\": \"room.obj\", \"scael\": 2}";
    CHECK_THROWS_AS(render::load_scene(dir.path / "typo.json"), InputError);
  }
  render::RenderConfig cfg;
  cfg.msaa_samples = 3;
  CHECK_THROWS_AS(render::StereoRenderer(cfg, test::marker_scene(), euroc_cam0(), euroc_cam1()),
                  InputError);
  CHECK_THROWS_AS(
      render::parse_render_config(parse_json_text("{\"backend\": \"vulkan\"}", "t"), "t"),
      InputError);
  CHECK_THROWS_AS(render::parse_render_config(parse_json_text("{\"nosie\": true}", "t"), "t"),
                  InputError);
}
