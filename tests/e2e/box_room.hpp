#pragma once
// A fast stand-in renderer for end-to-end tests: a closed box room whose six faces carry a
// deterministic corner-rich texture (1 cm texels), ray-cast per pixel through core's camera
// model (distortion included), bilinear texture lookup, small Gaussian pixel noise. About
// 5-10 ms per stereo frame in Release, so tests can write sequences with images through
// sim::write_sequence without the OpenGL renderer (~1.6 s per stereo frame on this machine).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/simulate.hpp"

namespace vifault::e2e {

struct BoxRoom {
  Vec3 lo = Vec3::Zero();  ///< room corners [m]
  Vec3 hi = Vec3::Zero();
  double texel_m = 0.01;
  std::array<cv::Mat, 6> face;  ///< face 2a (+0: wall at lo[a], +1: at hi[a]); CV_8UC1
};

/// Corner-rich texture of w x h texels: coarse blobs plus overlapping filled rectangles.
inline cv::Mat box_texture(int w, int h, Rng& rng) {
  cv::Mat low(std::max(2, h / 32), std::max(2, w / 32), CV_8UC1);
  for (int r = 0; r < low.rows; ++r)
    for (int c = 0; c < low.cols; ++c)
      low.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(40 + rng.uniform_int(176));
  cv::Mat tex;
  cv::resize(low, tex, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  const long n = static_cast<long>(w) * h / 350;  // ~30 rectangles per m^2 at 1 cm texels
  for (long i = 0; i < n; ++i) {
    const int x = static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>(w)));
    const int y = static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>(h)));
    const int rw = 4 + static_cast<int>(rng.uniform_int(30));
    const int rh = 4 + static_cast<int>(rng.uniform_int(30));
    cv::rectangle(tex, cv::Rect(x, y, rw, rh), cv::Scalar(double(rng.uniform_int(256))),
                  cv::FILLED);
  }
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  return tex;
}

inline BoxRoom make_box_room(const Vec3& lo, const Vec3& hi, std::uint64_t seed,
                             double texel_m = 0.01) {
  BoxRoom room;
  room.lo = lo;
  room.hi = hi;
  room.texel_m = texel_m;
  Rng rng = Rng::stream(seed, "e2e.box_room");
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int w = static_cast<int>(std::ceil((hi[b] - lo[b]) / texel_m)) + 2;
    const int h = static_cast<int>(std::ceil((hi[c] - lo[c]) / texel_m)) + 2;
    for (int s = 0; s < 2; ++s) room.face[2 * a + s] = box_texture(w, h, rng);
  }
  return room;
}

/// The room around a trajectory: its bounds plus `margin_m` sideways, floor at z = 0 and the
/// ceiling at least 1.2 m above the highest pose.
inline BoxRoom box_room_around(const std::vector<GroundTruthState>& gt, std::uint64_t seed,
                               double margin_m = 2.5) {
  Vec3 lo = Vec3::Constant(1e30), hi = Vec3::Constant(-1e30);
  for (const auto& g : gt) {
    lo = lo.cwiseMin(g.T_W_B.p);
    hi = hi.cwiseMax(g.T_W_B.p);
  }
  lo.head<2>() -= Vec2::Constant(margin_m);
  hi.head<2>() += Vec2::Constant(margin_m);
  lo.z() = std::min(0.0, lo.z() - 0.5);
  hi.z() = std::max(hi.z() + 1.2, 3.5);
  return make_box_room(lo, hi, seed);
}

/// Per-camera table of unprojected pixel rays (z = 1), NaN where unprojection fails.
struct RayTable {
  int W = 0, H = 0;
  std::vector<Vec3> ray_C;
  explicit RayTable(const CameraModel& cam) : W(cam.width()), H(cam.height()) {
    ray_C.resize(static_cast<std::size_t>(W) * H);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        Vec2 m;
        ray_C[static_cast<std::size_t>(v) * W + u] =
            cam.unproject(Vec2(u, v), m) ? Vec3(m.x(), m.y(), 1.0)
                                         : Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
      }
  }
};

/// Renders the room seen from T_W_C; `noise_sigma` grey levels of Gaussian noise from `rng`.
inline cv::Mat render_box(const BoxRoom& room, const RayTable& rays, const Pose& T_W_C,
                          double noise_sigma, Rng& rng) {
  cv::Mat img(rays.H, rays.W, CV_8UC1, cv::Scalar(0));
  const Mat3 R = T_W_C.R();
  const Vec3 o = T_W_C.p;
  for (int v = 0; v < rays.H; ++v) {
    auto* row = img.ptr<std::uint8_t>(v);
    for (int u = 0; u < rays.W; ++u) {
      const Vec3& r = rays.ray_C[static_cast<std::size_t>(v) * rays.W + u];
      if (!std::isfinite(r.x())) continue;
      const Vec3 d = R * r;
      double best = 1e30;
      int fa = 0, fs = 0;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-12) continue;
        const int s = d[a] > 0 ? 1 : 0;
        const double t = ((s ? room.hi[a] : room.lo[a]) - o[a]) / d[a];
        if (t > 0 && t < best) {
          best = t;
          fa = a;
          fs = s;
        }
      }
      const Vec3 x = o + best * d;
      const int b = (fa + 1) % 3, c = (fa + 2) % 3;
      const cv::Mat& tex = room.face[2 * fa + fs];
      const double tu = std::clamp((x[b] - room.lo[b]) / room.texel_m, 0.0, tex.cols - 2.0);
      const double tv = std::clamp((x[c] - room.lo[c]) / room.texel_m, 0.0, tex.rows - 2.0);
      const int iu = static_cast<int>(tu), iv = static_cast<int>(tv);
      const double fu = tu - iu, fv = tv - iv;
      const auto* t0 = tex.ptr<std::uint8_t>(iv) + iu;
      const auto* t1 = tex.ptr<std::uint8_t>(iv + 1) + iu;
      double g = (1 - fv) * ((1 - fu) * t0[0] + fu * t0[1]) + fv * ((1 - fu) * t1[0] + fu * t1[1]);
      if (noise_sigma > 0) g += noise_sigma * rng.gaussian();
      row[u] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  }
  return img;
}

/// An image callback for sim::write_sequence rendering the box room (deterministic per frame).
inline sim::ImageCallback box_room_images(const Sequence& seq, std::uint64_t seed,
                                          double noise_sigma = 2.0) {
  auto room = std::make_shared<BoxRoom>(box_room_around(seq.groundtruth, seed));
  auto rays0 = std::make_shared<RayTable>(seq.cam0.calib.model);
  auto rays1 = std::make_shared<RayTable>(seq.cam1.calib.model);
  const Pose T_B_C0 = seq.cam0.calib.T_B_C, T_B_C1 = seq.cam1.calib.T_B_C;
  return [=](std::size_t i, TimeNs, const Pose& T_W_B, sim::StereoFrame& f) {
    Rng rng = Rng::stream(seed ^ (0x9E3779B97F4A7C15ULL * (i + 1)), "e2e.pixel_noise");
    f.left = render_box(*room, *rays0, T_W_B * T_B_C0, noise_sigma, rng);
    f.right = render_box(*room, *rays1, T_W_B * T_B_C1, noise_sigma, rng);
  };
}

/// Simulates a sequence (xr_walk by default; cfg as `vifault simulate`) with box-room images
/// into `dir` (replaced if present). Returns the in-memory sequence (without images).
inline Sequence write_box_room_sequence(const std::filesystem::path& dir,
                                        const sim::SimulateConfig& cfg) {
  Sequence seq = sim::simulate_sequence(cfg);
  AtomicOutputDir out(dir, /*force=*/true);
  sim::WriteOptions wo;
  wo.images = box_room_images(seq, cfg.seed);
  sim::write_sequence(out.path(), seq, cfg, wo);
  out.commit();
  return seq;
}

}  // namespace vifault::e2e
