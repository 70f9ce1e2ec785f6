// The default industrial room has texture everywhere a headset in the flight volume looks:
// >= 150 FAST corners (threshold 20) over >= 10 of 16 grid cells, and no empty background.
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>

#include "render/render_test_util.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;

TEST_CASE("default room: every test view has well-spread FAST corners in both cameras") {
  render::RenderConfig cfg;  // defaults: the industrial room, noise on
  render::StereoRenderer r(cfg, euroc_cam0(), euroc_cam1());
  MESSAGE("scene " << r.scene().source << ": " << r.scene().triangle_count() << " triangles, "
                   << r.scene().textures.size() << " textures");
  Vec3 lo, hi;
  r.scene().bounds(lo, hi);
  // The hall holds the flight volume with clearance.
  CHECK(lo.x() < -3.5);
  CHECK(hi.x() > 3.5);
  CHECK(lo.y() < -3.8);
  CHECK(hi.y() > 4.7);
  CHECK(hi.z() > 3.3);
  // Corners and centre of the flight volume, looking along the axes and diagonals, level and
  // +-25 degrees pitch.
  const std::vector<Vec3> positions = {{-2.5, -2.8, 0.6}, {2.5, 3.7, 2.3}, {0.0, 0.45, 1.4},
                                       {2.5, -2.8, 1.7},  {-2.5, 3.7, 1.0}};
  const char* keep = std::getenv("VIFAULT_KEEP_RENDER");
  int n = 0;
  int worst_corners = 1 << 30, worst_cells = 16;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    for (int k = 0; k < 4; ++k) {
      const double yaw = (i * 0.7 + k) * M_PI / 2;
      const double pitch = (k % 3 - 1) * 25.0 * M_PI / 180.0;
      const auto img = r.render(test::look_pose(positions[i], yaw, pitch), n, n);
      for (int c = 0; c < 2; ++c) {
        const cv::Mat& im = c ? img.right : img.left;
        const auto s = test::fast_texture_stats(im);
        INFO("view " << n << " cam" << c << " at " << positions[i].transpose() << " yaw " << yaw
                     << " pitch " << pitch << ": " << s.corners << " corners in " << s.cells
                     << " cells");
        CHECK(s.corners >= 150);
        CHECK(s.cells >= 10);
        worst_corners = std::min(worst_corners, s.corners);
        worst_cells = std::min(worst_cells, s.cells);
        // No empty background: the hall is closed (0 DN before noise; sigma ~1 DN there).
        CHECK(cv::countNonZero(im <= 2) < 20);
        if (keep) cv::imwrite(std::string(keep) + std::to_string(n) + "_" + std::to_string(c) + ".png", im);
      }
      ++n;
    }
  }
  MESSAGE(n << " stereo views: fewest corners " << worst_corners << ", fewest cells "
            << worst_cells << " of 16");
}
