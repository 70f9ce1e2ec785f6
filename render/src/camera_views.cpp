#include "camera_views.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "vifault/core/error.hpp"

namespace vifault::render::detail {

std::optional<PinholeView> covering_pinhole(const CameraModel& model, double pinhole_scale) {
  const int W = model.width();
  const int H = model.height();
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  bool wide = false;
  auto extend = [&](double u, double v) {
    Vec2 m;
    if (!model.unproject(Vec2(u, v), m) || !m.allFinite()) {
      wide = true;  // beyond 90 degrees, or where undistortion fails: the cube map's rays
      return;
    }
    xmin = std::min(xmin, m.x());
    xmax = std::max(xmax, m.x());
    ymin = std::min(ymin, m.y());
    ymax = std::max(ymax, m.y());
  };
  const double margin = 2.0;
  for (double u = -margin; u <= W - 1 + margin; u += 1.0) {
    extend(u, -margin);
    extend(u, H - 1 + margin);
  }
  for (double v = -margin; v <= H - 1 + margin; v += 1.0) {
    extend(-margin, v);
    extend(W - 1 + margin, v);
  }
  const double max_tan = std::tan(75.0 * M_PI / 180.0);
  if (wide || xmax - xmin > 2 * max_tan || ymax - ymin > 2 * max_tan || xmin < -max_tan ||
      xmax > max_tan || ymin < -max_tan || ymax > max_tan) {
    return std::nullopt;
  }
  const Vec4& k = model.intrinsics();
  PinholeView p;
  p.fx = pinhole_scale * k[0];
  p.fy = pinhole_scale * k[1];
  p.cx = -xmin * p.fx + 1.0;
  p.cy = -ymin * p.fy + 1.0;
  p.width = static_cast<int>(std::ceil((xmax - xmin) * p.fx)) + 3;
  p.height = static_cast<int>(std::ceil((ymax - ymin) * p.fy)) + 3;
  return p;
}

Eigen::Matrix4f gl_projection(const PinholeView& p, double near_m, double far_m) {
  const double n = near_m;
  const double f = far_m;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * p.fx / p.width;
  P(0, 2) = 2 * (p.cx + 0.5) / p.width - 1;
  P(1, 1) = 2 * p.fy / p.height;
  P(1, 2) = 2 * (p.cy + 0.5) / p.height - 1;
  P(2, 2) = (f + n) / (f - n);
  P(2, 3) = -2 * f * n / (f - n);
  P(3, 2) = 1;
  return P.cast<float>();
}

namespace {

/// cam.faces and cam.pin: the covering pinhole, or a cube map (plan_cube_faces)
/// where no pinhole covers the view or where the pinhole would draw more pixels than the
/// cube's faces (each cropped to the rays on it, at the larger focal length): xr_headset's
/// pinhole 1391x1046, its cube 756k pixels in five faces, 74 instead of 105 ms per stereo
/// frame (bench_pipeline). The cube is only planned where the pinhole draws more than three
/// times the image's (scaled) pixels: EuRoC's draws 1.9 times. Returns whether it is the
/// pinhole.
bool choose_views(const CameraCalib& calib, const RenderConfig& cfg, CameraViews& cam) {
  const CameraModel& model = calib.model;
  const Vec4& k = model.intrinsics();
  const std::optional<PinholeView> pin = covering_pinhole(model, cfg.pinhole_scale);
  const double pin_px = pin ? static_cast<double>(pin->width) * pin->height : 0.0;
  const double scaled = cfg.pinhole_scale * cfg.pinhole_scale * model.width() * model.height();
  cam.faces.clear();
  if (!pin || pin_px > 3.0 * scaled) {
    cam.faces = plan_cube_faces(model, cfg.pinhole_scale * std::max(k[0], k[1]),
                                cfg.warp_samples, calib.comment);
    double drawn = 0;
    for (const auto& f : cam.faces) drawn += static_cast<double>(f.pin.width) * f.pin.height;
    if (pin && drawn >= pin_px) cam.faces.clear();
  }
  if (cam.faces.empty()) {
    ViewFace single;
    single.pin = *pin;
    cam.faces.push_back(single);
    cam.pin = *pin;
    return true;
  }
  cam.pin = cam.faces.front().pin;
  cam.pin.width = 0;
  for (const auto& f : cam.faces) cam.pin.width = std::max(cam.pin.width, f.pin.width);
  cam.pin.height = cam.faces.back().y0 + cam.faces.back().pin.height;
  return false;
}

}  // namespace

// The views of the camera (choose_views), their projections, the vignetting map and the warp
// maps: through core's unproject() for the pinhole, its ray() for a cube map.
CameraViews plan_camera_views(const CameraCalib& calib, const RenderConfig& cfg) {
  CameraViews cam;
  const CameraModel& model = calib.model;
  const int W = model.width();
  const int H = model.height();
  const Vec4& k = model.intrinsics();
  const bool fits = choose_views(calib, cfg, cam);
  if (cam.pin.width > 8192 || cam.pin.height > 8192) {
    throw InputError("render: camera '" + calib.comment + "': pinhole image " +
                     std::to_string(cam.pin.width) + "x" + std::to_string(cam.pin.height) +
                     " too large; lower pinhole_scale");
  }
  cam.proj.clear();
  for (const auto& face : cam.faces)
    cam.proj.push_back(gl_projection(face.pin, cfg.near_m, cfg.far_m));

  const double r_corner =
      std::max({Vec2(k[2], k[3]).norm(), Vec2(W - 1 - k[2], k[3]).norm(),
                Vec2(k[2], H - 1 - k[3]).norm(), Vec2(W - 1 - k[2], H - 1 - k[3]).norm()});
  cam.vignette.create(H, W, CV_32FC1);
  for (int v = 0; v < H; ++v) {
    auto* vg = cam.vignette.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const double r = Vec2(u - k[2], v - k[3]).norm() / r_corner;
      vg[u] = static_cast<float>(1.0 - cfg.vignetting * r * r);
    }
  }
  // Warp maps: output pixel -> pinhole pixel through core's unproject (exact to the model),
  // or -> atlas pixel through its ray().
  auto maps = [&](int s, cv::Mat& mx, cv::Mat& my) {
    if (fits) {
      build_warp_maps(model, cam.pin, s, calib.comment, mx, my);
    } else {
      build_cube_warp_maps(model, cam.faces, s, calib.comment, mx, my);
    }
  };
  const cv::Size size(cam.pin.width, cam.pin.height);
  maps(1, cam.map_x, cam.map_y);  // depth: nearest
  if (cfg.warp_samples > 1) {
    cv::Mat sx, sy;
    maps(cfg.warp_samples, sx, sy);
    cam.warp = LensWarp(sx, sy, cfg.warp_samples, size);
  } else {
    cam.warp = LensWarp(cam.map_x, cam.map_y, 1, size);
  }
  return cam;
}

}  // namespace vifault::render::detail
