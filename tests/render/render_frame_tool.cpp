// render_frame_tool <scene> <out_prefix> [osmesa|egl]: renders one stereo frame (noise on,
// fixed pose and seed) and writes <out_prefix>_left.png and <out_prefix>_right.png. The
// determinism test runs it under different LP_NUM_THREADS.
#include <cstdio>
#include <exception>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "render/render_test_util.hpp"
#include "vifault/render/stereo_renderer.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: render_frame_tool <scene> <out_prefix> [osmesa|egl]\n");
    return 2;
  }
  try {
    vifault::render::RenderConfig cfg;
    cfg.scene = argv[1];
    if (argc > 3) cfg.backend = argv[3];
    vifault::render::StereoRenderer r(cfg, vifault::euroc_cam0(), vifault::euroc_cam1());
    const vifault::Pose T_W_B = vifault::test::look_pose(vifault::Vec3(-0.4, 0.3, 1.5), 0.3, 0.1);
    const auto img = r.render(T_W_B, 1'000'000'000, 42);
    const std::string out = argv[2];
    if (!cv::imwrite(out + "_left.png", img.left) || !cv::imwrite(out + "_right.png", img.right)) {
      std::fprintf(stderr, "render_frame_tool: cannot write %s_*.png\n", out.c_str());
      return 1;
    }
    std::printf("%s\n", r.gl_description().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_frame_tool: %s\n", e.what());
    return 1;
  }
  return 0;
}
