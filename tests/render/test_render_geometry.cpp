// Geometry of the rendered images: marker centroids against core's projection (with the
// EuRoC distortion, out to the corners) and depth maps against the scene's planes.
#include <doctest/doctest.h>

#include <filesystem>
#include <vector>

#include "render/render_test_util.hpp"
#include "vifault/core/rig.hpp"
#include "vifault/render/stereo_renderer.hpp"

using namespace vifault;

namespace {

render::RenderConfig clean_config() {
  render::RenderConfig cfg;
  cfg.noise = false;
  cfg.vignetting = 0.0;
  return cfg;
}

/// Intensity-weighted centroid of the window of half-size r around uv0.
Vec2 centroid(const cv::Mat& img, const Vec2& uv0, int r) {
  double sw = 0, su = 0, sv = 0;
  const int u0 = static_cast<int>(std::lround(uv0.x()));
  const int v0 = static_cast<int>(std::lround(uv0.y()));
  for (int v = std::max(0, v0 - r); v <= std::min(img.rows - 1, v0 + r); ++v) {
    for (int u = std::max(0, u0 - r); u <= std::min(img.cols - 1, u0 + r); ++u) {
      const double w = img.at<std::uint8_t>(v, u);
      sw += w;
      su += w * u;
      sv += w * v;
    }
  }
  return sw > 0 ? Vec2(su / sw, sv / sw) : Vec2(-1, -1);
}

}  // namespace

namespace {
/// The EuRoC rig with its lenses described by an equidistant (Kannala-Brandt) model instead:
/// same resolution and focal lengths, a mild fisheye distortion.
CameraCalib equidistant(CameraCalib c, double k1, double k2) {
  c.model = CameraModel(c.model.width(), c.model.height(), c.model.intrinsics(),
                        DistortionModel::kEquidistant, Vec4(k1, k2, 0.0, 0.0));
  return c;
}

void check_markers(bool equi) {
  const CameraCalib cams[2] = {equi ? equidistant(euroc_cam0(), -0.02, 0.004) : euroc_cam0(),
                               equi ? equidistant(euroc_cam1(), -0.015, 0.003) : euroc_cam1()};
  const Pose T_W_B = test::look_pose(Vec3(0.2, -0.1, 1.4), 0.4, -0.05);
  render::Scene scene = test::marker_scene();
  // Markers at 2 m depth behind chosen pixels of each camera, including the corners.
  const std::vector<Vec2> targets = {{376, 240}, {12, 12},   {740, 12},  {12, 468}, {740, 468},
                                     {376, 14},  {376, 466}, {14, 240},  {738, 240}, {200, 120},
                                     {560, 360}, {610, 95}};
  std::vector<Vec3> points_W;
  for (int c = 0; c < 2; ++c) {
    const Pose T_W_C = T_W_B * cams[c].T_B_C;
    for (const auto& uv : targets) {
      Vec3 f;
      REQUIRE(cams[c].model.bearing(uv + Vec2(c == 0 ? 0.0 : 0.37, c == 0 ? 0.0 : 0.21), f));
      const Vec3 p_C = f * (2.0 / f.z());
      const Vec3 p_W = T_W_C * p_C;
      // A square about 2.5 px wide at the centre, facing the camera.
      const double half = 1.25 * 2.0 / cams[c].model.intrinsics()[0];
      const Vec3 n = (T_W_C.p - p_W).normalized();
      const Vec3 a = n.cross(Vec3::UnitZ()).normalized() * half;
      const Vec3 b = n.cross(a).normalized() * half;
      test::add_quad(scene, 0, p_W, a, b);
      points_W.push_back(p_W);
    }
  }
  render::StereoRenderer r(clean_config(), scene, cams[0], cams[1]);
  const auto img = r.render(T_W_B, 0, 1);
  int checked = 0;
  double worst = 0;
  for (int c = 0; c < 2; ++c) {
    const cv::Mat& im = c == 0 ? img.left : img.right;
    const Pose T_C_W = (T_W_B * cams[c].T_B_C).inverse();
    for (std::size_t i = 0; i < points_W.size(); ++i) {
      Vec2 uv;
      if (!cams[c].model.project(T_C_W * points_W[i], uv) || !cams[c].model.in_image(uv, 6.0)) {
        continue;
      }
      // Skip markers that a neighbour (the other camera's set) would fall into.
      bool crowded = false;
      for (std::size_t j = 0; j < points_W.size(); ++j) {
        Vec2 uvj;
        if (j != i && cams[c].model.project(T_C_W * points_W[j], uvj) && (uvj - uv).norm() < 12) {
          crowded = true;
        }
      }
      if (crowded) continue;
      const Vec2 got = centroid(im, uv, 4);
      const double err = (got - uv).norm();
      worst = std::max(worst, err);
      INFO("cam" << c << " marker " << i << " at " << uv.transpose() << " centroid "
                 << got.transpose());
      CHECK(err < 0.3);
      ++checked;
    }
  }
  MESSAGE(std::string(equi ? "equidistant" : "radial-tangential") << ": checked " << checked
                                                       << " markers, worst centroid error " << worst << " px");
  CHECK(checked >= 20);
}
}  // namespace

TEST_CASE("marker centroids match the camera model's projection within 0.3 px in both cameras") {
  SUBCASE("radial-tangential (EuRoC)") { check_markers(false); }
  SUBCASE("equidistant") { check_markers(true); }
}

namespace {
/// Markers 2 m out along the rays of chosen pixels of each camera of a shipped rig (corners and
/// edges included, beyond 90 degrees off axis where the lens sees that far), their centroids
/// against CameraModel::project_ray. Returns the number of markers checked at 80 degrees or
/// more off axis.
int check_rig_markers(const std::string& name, int* checked_out) {
  const Rig rig = read_kalibr_rig(std::filesystem::path(VIFAULT_RIGS_DIR) / name);
  const CameraCalib cams[2] = {rig.cam0, rig.cam1};
  const Pose T_W_B(Quat(Eigen::AngleAxisd(0.3, Vec3(0.2, -0.5, 1.0).normalized())),
                   Vec3(0.2, -0.1, 1.4));
  render::Scene scene = test::marker_scene();
  std::vector<Vec3> points_W;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& m = cams[c].model;
    const double W = m.width(), H = m.height();
    const Pose T_W_C = T_W_B * cams[c].T_B_C;
    const double o = c == 0 ? 0.0 : 0.37;
    for (const Vec2& uv : std::vector<Vec2>{{W / 2, H / 2}, {12, 12}, {W - 12, 12}, {12, H - 12},
                                            {W - 12, H - 12}, {W / 2, 14}, {W / 2, H - 14},
                                            {14, H / 2}, {W - 14, H / 2}, {W * 0.27, H * 0.25},
                                            {W * 0.74, H * 0.75}, {W * 0.81, H * 0.2},
                                            {40, 40}, {W - 40, H - 40}}) {
      Vec3 f;
      REQUIRE(m.ray(uv + Vec2(o, 0.6 * o), f));
      const Vec3 p_W = T_W_C * (2.0 * f);
      // A square about 2.5 px wide where the lens is least magnifying, facing the camera.
      const double half = 1.25 * 2.0 / m.intrinsics()[0];
      const Vec3 n = (T_W_C.p - p_W).normalized();
      const Vec3 a = n.cross(n.cross(Vec3::UnitZ()).norm() > 0.1 ? Vec3::UnitZ() : Vec3::UnitX())
                         .normalized() * half;
      const Vec3 b = n.cross(a).normalized() * half;
      test::add_quad(scene, 0, p_W, a, b);
      points_W.push_back(p_W);
    }
  }
  render::StereoRenderer r(clean_config(), scene, cams[0], cams[1]);
  const auto img = r.render(T_W_B, 0, 1);
  int checked = 0, wide = 0;
  double worst = 0, widest = 0;
  for (int c = 0; c < 2; ++c) {
    const cv::Mat& im = c == 0 ? img.left : img.right;
    const CameraModel& m = cams[c].model;
    const Pose T_C_W = (T_W_B * cams[c].T_B_C).inverse();
    for (std::size_t i = 0; i < points_W.size(); ++i) {
      const Vec3 p_C = T_C_W * points_W[i];
      Vec2 uv;
      if (!m.project_ray(p_C.normalized(), uv) || !m.in_image(uv, 6.0)) continue;
      bool crowded = false;
      for (std::size_t j = 0; j < points_W.size(); ++j) {
        Vec2 uvj;
        if (j != i && m.project_ray((T_C_W * points_W[j]).normalized(), uvj) &&
            (uvj - uv).norm() < 14) {
          crowded = true;
        }
      }
      if (crowded) continue;
      const Vec2 got = centroid(im, uv, 4);
      const double err = (got - uv).norm();
      const double angle = std::acos(std::clamp(p_C.normalized().z(), -1.0, 1.0)) * 180 / M_PI;
      worst = std::max(worst, err);
      widest = std::max(widest, angle);
      INFO(name << " cam" << c << " marker " << i << " at " << uv.transpose() << ", " << angle
                << " deg off axis: centroid " << got.transpose());
      CHECK(err < 0.3);
      ++checked;
      if (angle >= 80.0) ++wide;
    }
  }
  MESSAGE(name << ": checked " << checked << " markers (" << wide
               << " at 80 degrees or more off axis, the widest " << widest
               << " deg), worst centroid error " << worst << " px");
  *checked_out = checked;
  return wide;
}
}  // namespace

TEST_CASE("marker centroids on every shipped rig within 0.3 px, out to the lens's edge") {
  int checked = 0;
  SUBCASE("euroc") {
    check_rig_markers("euroc", &checked);
    CHECK(checked >= 20);
  }
  SUBCASE("xr_headset") {
    check_rig_markers("xr_headset", &checked);
    CHECK(checked >= 20);
  }
  SUBCASE("tumvi (a cube map: beyond 90 degrees off axis)") {
    CHECK(check_rig_markers("tumvi", &checked) >= 8);
    CHECK(checked >= 20);
  }
}

TEST_CASE("depth maps agree with the scene geometry within 1 mm at 2 m") {
  const CameraCalib cams[2] = {euroc_cam0(), euroc_cam1()};
  render::RenderConfig cfg = clean_config();
  cfg.depth = true;
  const Pose T_W_B = test::look_pose(Vec3(0.0, 0.0, 1.5), 0.0, 0.0);
  // A wall at x = 2 m, 20 m wide (fills both views), and a tilted plane patch in front of it.
  render::Scene scene = test::marker_scene();
  test::add_quad(scene, 1, Vec3(2.0, 0, 1.5), Vec3(0, 10, 0), Vec3(0, 0, 10));
  const Vec3 c_tilt(1.6, -0.3, 1.3);
  const Vec3 a_tilt = Vec3(0.12, 0.25, 0.0);
  const Vec3 b_tilt(0, 0, 0.15);
  test::add_quad(scene, 1, c_tilt, a_tilt, b_tilt);
  const Vec3 n_tilt = a_tilt.cross(b_tilt).normalized();
  render::StereoRenderer r(cfg, scene, cams[0], cams[1]);
  const auto img = r.render(T_W_B, 0, 1);
  REQUIRE(img.depth0.type() == CV_16UC1);
  REQUIRE(img.depth1.type() == CV_16UC1);
  for (int c = 0; c < 2; ++c) {
    const cv::Mat& d = c == 0 ? img.depth0 : img.depth1;
    const Pose T_W_C = T_W_B * cams[c].T_B_C;
    int n_wall = 0, n_on_tilt = 0, n_bad = 0;
    double worst = 0;
    for (int v = 0; v < d.rows; v += 3) {
      for (int u = 0; u < d.cols; u += 3) {
        Vec3 f_C;
        REQUIRE(cams[c].model.bearing(Vec2(u, v), f_C));
        const Vec3 f_W = T_W_C.q * f_C;
        // Ray-plane intersections: the nearer hit is what the pixel sees.
        double s = (2.0 - T_W_C.p.x()) / f_W.x();
        bool tilt = false;
        const double s_t = n_tilt.dot(c_tilt - T_W_C.p) / n_tilt.dot(f_W);
        if (s_t > 0 && s_t < s) {
          const Vec3 q = T_W_C.p + s_t * f_W - c_tilt;
          const double qa = q.dot(a_tilt) / a_tilt.squaredNorm();
          const double qb = q.dot(b_tilt) / b_tilt.squaredNorm();
          // Stay clear of the patch's edges (a pixel's footprint is ~4 mm there).
          if (std::abs(qa) < 0.97 && std::abs(qb) < 0.97) {
            s = s_t;
            tilt = true;
          } else if (std::abs(qa) < 1.03 && std::abs(qb) < 1.03) {
            continue;
          }
        }
        const double z_mm = 1000.0 * s * f_C.z();
        const double got = d.at<std::uint16_t>(v, u);
        const double err = std::abs(got - z_mm);
        worst = std::max(worst, err);
        // 1 mm model tolerance plus 0.5 mm rounding to whole millimetres.
        if (err > 1.5) ++n_bad;
        (tilt ? n_on_tilt : n_wall)++;
      }
    }
    MESSAGE("cam" << c << ": " << n_wall << " wall and " << n_on_tilt << " tilted samples, worst "
                  << worst << " mm");
    CHECK(n_bad == 0);
    CHECK(n_on_tilt > 300);
    CHECK(n_wall > 20000);
  }
}
