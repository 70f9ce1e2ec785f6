// The end-to-end tests' CPU box room (box_room.hpp) against the OpenGL renderer: the same room
// (faces, textures, texel mapping) as an in-memory scene, rendered at the same poses through
// both with lighting, vignetting and noise off. Same geometry: the shift between the two
// images by phase correlation in each quadrant and the centre; same intensities: a gain and
// offset fit, and the residual.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "e2e/box_room.hpp"
#include "render/render_test_util.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;

namespace {

/// The box room as a scene: one textured quad per face, normalized UVs with the texel centres
/// where the CPU renderer puts its texels (texel i at i * texel_m), ambient 1, albedo 1.
render::Scene box_scene(const e2e::BoxRoom& room) {
  render::Scene s;
  s.source = "e2e box room";
  s.ambient = 1.0;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      const cv::Mat& tex = room.face[static_cast<std::size_t>(2 * a + side)];
      render::SceneTexture t;
      t.source = "box face " + std::to_string(2 * a + side);
      t.grey = tex;
      s.textures.push_back(t);
      render::SceneMaterial m;
      m.name = t.source;
      m.albedo = 1.0;
      m.texture = static_cast<int>(s.textures.size()) - 1;
      s.materials.push_back(m);
      render::SceneMesh mesh;
      mesh.material = static_cast<int>(s.materials.size()) - 1;
      const double x_a = side ? room.hi[a] : room.lo[a];
      const double corners[4][2] = {{room.lo[b], room.lo[c]},
                                    {room.hi[b], room.lo[c]},
                                    {room.hi[b], room.hi[c]},
                                    {room.lo[b], room.hi[c]}};
      for (const auto& q : corners) {
        Vec3 p;
        p[a] = x_a;
        p[b] = q[0];
        p[c] = q[1];
        Vec3 n = Vec3::Zero();
        n[a] = side ? -1.0 : 1.0;  // inwards
        for (int k = 0; k < 3; ++k) {
          mesh.positions.push_back(static_cast<float>(p[k]));
          mesh.normals.push_back(static_cast<float>(n[k]));
        }
        mesh.uvs.push_back(static_cast<float>(((q[0] - room.lo[b]) / room.texel_m + 0.5) /
                                              tex.cols));
        mesh.uvs.push_back(static_cast<float>(((q[1] - room.lo[c]) / room.texel_m + 0.5) /
                                              tex.rows));
      }
      mesh.indices = {0, 1, 2, 0, 2, 3};
      s.meshes.push_back(std::move(mesh));
    }
  }
  return s;
}

/// Sub-pixel shift of b against a in a window (phase correlation, Hann window).
cv::Point2d shift_in(const cv::Mat& a, const cv::Mat& b, const cv::Rect& r) {
  cv::Mat fa, fb, hann;
  a(r).convertTo(fa, CV_64F);
  b(r).convertTo(fb, CV_64F);
  cv::createHanningWindow(hann, r.size(), CV_64F);
  return cv::phaseCorrelate(fa, fb, hann);
}

}  // namespace

TEST_CASE("the CPU box room and the GL renderer agree: same geometry to 0.3 px, same "
          "intensities") {
  const e2e::BoxRoom room = e2e::make_box_room(Vec3(-3, -3, 0), Vec3(3, 3, 3), 5);
  render::RenderConfig rc;
  rc.noise = false;
  rc.vignetting = 0.0;
  const CameraCalib cam0 = euroc_cam0(), cam1 = euroc_cam1();
  render::StereoRenderer gl(rc, box_scene(room), cam0, cam1);
  const e2e::RayTable rays0(cam0.model), rays1(cam1.model);
  Rng rng(1);
  struct View {
    Vec3 p;
    double yaw, pitch;
  };
  const std::vector<View> views = {{Vec3(0.3, -0.4, 1.6), 0.4, 0.05},
                                   {Vec3(-1.0, 0.8, 1.4), 2.6, -0.3},
                                   {Vec3(1.2, 1.0, 1.7), -2.0, 0.25}};
  double worst_shift = 0.0, worst_resid = 0.0;
  for (const View& v : views) {
    const Pose T_W_B = test::look_pose(v.p, v.yaw, v.pitch);
    const render::StereoImages g = gl.render(T_W_B, 0, 1);
    const cv::Mat c0 = e2e::render_box(room, rays0, T_W_B * cam0.T_B_C, 0.0, rng);
    const cv::Mat c1 = e2e::render_box(room, rays1, T_W_B * cam1.T_B_C, 0.0, rng);
    if (const char* keep = std::getenv("VIFAULT_KEEP_RENDER")) {
      cv::imwrite(std::string(keep) + "_cpu.png", c0);
      cv::imwrite(std::string(keep) + "_gl.png", g.left);
    }
    for (int cam = 0; cam < 2; ++cam) {
      const cv::Mat& a = cam ? c1 : c0;
      const cv::Mat& b = cam ? g.right : g.left;
      REQUIRE(a.size() == b.size());
      // Intensities: b = k a + o over the pixels both rendered.
      double sa = 0, sb = 0, saa = 0, sab = 0;
      std::vector<double> resid;
      int n = 0;
      for (int r = 0; r < a.rows; ++r)
        for (int col = 0; col < a.cols; ++col) {
          const double x = a.at<std::uint8_t>(r, col), y = b.at<std::uint8_t>(r, col);
          if (x == 0) continue;  // no ray (unprojection failed at the far corners)
          sa += x;
          sb += y;
          saa += x * x;
          sab += x * y;
          ++n;
        }
      REQUIRE(n > a.rows * a.cols / 2);
      const double k = (n * sab - sa * sb) / (n * saa - sa * sa);
      const double o = (sb - k * sa) / n;
      for (int r = 0; r < a.rows; ++r)
        for (int col = 0; col < a.cols; ++col) {
          const double x = a.at<std::uint8_t>(r, col);
          if (x != 0) resid.push_back(std::abs(b.at<std::uint8_t>(r, col) - (k * x + o)));
        }
      std::nth_element(resid.begin(), resid.begin() + resid.size() / 2, resid.end());
      const double med = resid[resid.size() / 2];
      // Geometry: the shift in the four quadrants and the centre.
      const int w = a.cols / 2, h = a.rows / 2;
      const std::vector<cv::Rect> windows = {cv::Rect(0, 0, w, h), cv::Rect(w, 0, w, h),
                                             cv::Rect(0, h, w, h), cv::Rect(w, h, w, h),
                                             cv::Rect(w / 2, h / 2, w, h)};
      double shift = 0.0;
      for (const cv::Rect& r : windows) {
        const cv::Point2d d = shift_in(a, b, r);
        shift = std::max(shift, std::hypot(d.x, d.y));
      }
      const cv::Point2d dc = shift_in(a, b, windows.back());
      const double centre = std::hypot(dc.x, dc.y);
      MESSAGE("view at " << v.p.transpose() << ", cam" << cam << ": gain " << k << ", offset "
                         << o << ", median residual " << med << " DN, largest shift " << shift
                         << " px");
      CHECK(k == doctest::Approx(1.0).epsilon(0.05));
      CHECK(std::abs(o) < 8.0);
      // Measured: median residual 0.24-0.83 DN; shifts 0.03-0.07 px in the centre, up to 0.20 px
      // in a corner quadrant looking down at the floor (the GL path's pinhole render and
      // distortion warp against the per-pixel ray cast).
      CHECK(med < 3.0);
      CHECK(centre < 0.1);
      CHECK(shift < 0.3);
      worst_shift = std::max(worst_shift, shift);
      worst_resid = std::max(worst_resid, med);
    }
  }
  MESSAGE("largest shift " << worst_shift << " px, largest median residual " << worst_resid
                           << " DN");
}
