// A glTF 2.0 scene (separate .bin buffer and PNG texture, y up) through the scene JSON:
// geometry, up-axis conversion, material texture and a render of it.
#include <doctest/doctest.h>

#include <cstdint>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "render/render_test_util.hpp"
#include "test_util.hpp"
#include "vifault/core/io.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;
namespace fs = std::filesystem;

namespace {

/// A 2 m x 2 m textured wall 3 m in front of the origin along glTF's -z, from y = 0 to 2 (up).
void write_gltf_wall(const fs::path& dir) {
  const float pos[12] = {-1, 0, -3, 1, 0, -3, 1, 2, -3, -1, 2, -3};
  const float nrm[12] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  const float uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
  const std::uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
  std::ofstream bin(dir / "wall.bin", std::ios::binary);
  bin.write(reinterpret_cast<const char*>(pos), sizeof pos);
  bin.write(reinterpret_cast<const char*>(nrm), sizeof nrm);
  bin.write(reinterpret_cast<const char*>(uv), sizeof uv);
  bin.write(reinterpret_cast<const char*>(idx), sizeof idx);
  bin.close();
  cv::Mat checker(64, 64, CV_8UC1);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) checker.at<std::uint8_t>(r, c) = ((r / 8 + c / 8) % 2) ? 220 : 30;
  REQUIRE(cv::imwrite((dir / "checker.png").string(), checker));
  write_text_file(dir / "wall.gltf", R"({
  "asset": {"version": "2.0"},
  "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                              "indices": 3, "material": 0}]}],
  "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                          "baseColorFactor": [0.8, 0.8, 0.8, 1.0]}}],
  "textures": [{"source": 0}], "images": [{"uri": "checker.png"}],
  "buffers": [{"uri": "wall.bin", "byteLength": 140}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                  {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                  {"buffer": 0, "byteOffset": 96, "byteLength": 32},
                  {"buffer": 0, "byteOffset": 128, "byteLength": 12}],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -3], "max": [1, 2, -3]},
    {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
    {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}]
})");
  write_text_file(dir / "scene.json", R"({"model": "wall.gltf", "up_axis": "y", "ambient": 1.0})");
}

}  // namespace

TEST_CASE("a glTF 2.0 scene loads with its texture, turns y-up into z-up, and renders") {
  test::TempDir d("gltf");
  write_gltf_wall(d.path);
  const render::Scene scene = render::load_scene(d.path / "scene.json");
  CHECK(scene.triangle_count() == 2);
  REQUIRE(scene.textures.size() == 1);
  CHECK(scene.textures[0].grey.cols == 64);
  CHECK(scene.textures[0].grey.rows == 64);
  Vec3 lo, hi;
  scene.bounds(lo, hi);
  // glTF (x, y, z) -> world (x, -z, y): the wall stands at y = 3, from z = 0 to 2.
  CHECK(lo.x() == doctest::Approx(-1.0));
  CHECK(hi.x() == doctest::Approx(1.0));
  CHECK(lo.y() == doctest::Approx(3.0));
  CHECK(hi.y() == doctest::Approx(3.0));
  CHECK(lo.z() == doctest::Approx(0.0));
  CHECK(hi.z() == doctest::Approx(2.0));

  render::RenderConfig cfg;
  cfg.scene = (d.path / "scene.json").string();
  cfg.noise = false;
  cfg.vignetting = 0.0;
  render::StereoRenderer r(cfg, euroc_cam0(), euroc_cam1());
  // From (0, 0, 1) looking along +y at the wall's centre.
  const auto img = r.render(test::look_pose(Vec3(0, 0, 1), M_PI / 2, 0.0), 0, 1);
  const cv::Mat& im = img.left;
  cv::Scalar mean, sd;
  cv::meanStdDev(im(cv::Rect(376 - 60, 240 - 60, 120, 120)), mean, sd);
  INFO("centre mean " << mean[0] << " sd " << sd[0]);
  CHECK(sd[0] > 40.0);    // the checker texture, not a flat colour
  CHECK(mean[0] > 40.0);
  // Outside the 2 m wall (about +-150 px at 3 m) there is only the background.
  CHECK(cv::countNonZero(im(cv::Rect(0, 0, 100, 480))) == 0);
  CHECK(cv::countNonZero(im(cv::Rect(652, 0, 100, 480))) == 0);
}
