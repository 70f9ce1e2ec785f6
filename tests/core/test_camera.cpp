#include <doctest/doctest.h>

#include "numdiff.hpp"
#include "vifault/core/camera.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"

using namespace vifault;

namespace {
std::vector<CameraModel> models() {
  return {euroc_cam0().model, euroc_cam1().model,
          CameraModel(752, 480, Vec4(460, 460, 376, 240), DistortionModel::kEquidistant,
                      Vec4(-0.01, 0.02, -0.003, 0.001))};
}
}  // namespace

TEST_CASE("project Jacobian matches central differences") {
  Rng rng(4);
  for (const auto& cam : models()) {
    for (int i = 0; i < 100; ++i) {
      const Vec3 p(rng.uniform(-1, 1), rng.uniform(-0.7, 0.7), rng.uniform(1, 5));
      Vec2 uv;
      Mat23 J;
      REQUIRE(cam.project(p, uv, &J));
      const Eigen::MatrixXd Jn = test::central_difference(
          [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
            Vec2 a;
            cam.project(p + Vec3(d), a);
            return a;
          },
          3, 1e-6);
      CHECK((J - Jn).norm() < 1e-4 * (1.0 + J.norm()));
    }
  }
}

TEST_CASE("unproject inverts project over the whole image") {
  for (const auto& cam : models()) {
    for (double u = 0; u < 752; u += 37.5) {
      for (double v = 0; v < 480; v += 31.0) {
        Vec3 f;
        REQUIRE(cam.bearing(Vec2(u, v), f));
        Vec2 uv;
        REQUIRE(cam.project(3.0 * f, uv));
        CHECK((uv - Vec2(u, v)).norm() < 1e-6);
      }
    }
  }
}

TEST_CASE("ray and project_ray: inverse of each other beyond 90 degrees on an equidistant lens") {
  // TUM-VI's cam0 (its corners see about 108 degrees off axis).
  const CameraModel tumvi(512, 512, Vec4(190.978, 190.973, 254.932, 256.897),
                          DistortionModel::kEquidistant, Vec4(0.00348, 0.000715, -0.00205, 0.000203));
  double widest = 0;
  for (double u = 0; u < 512; u += 15.5) {
    for (double v = 0; v < 512; v += 15.5) {
      Vec3 f;
      REQUIRE(tumvi.ray(Vec2(u, v), f));
      CHECK(std::abs(f.norm() - 1.0) < 1e-12);
      widest = std::max(widest, std::acos(f.z()));
      Vec2 uv;
      REQUIRE(tumvi.project_ray(f, uv));
      CHECK((uv - Vec2(u, v)).norm() < 1e-9);
      if (f.z() > 0.2) {  // in front: the same ray as bearing()
        Vec3 b;
        REQUIRE(tumvi.bearing(Vec2(u, v), b));
        CHECK((b - f).norm() < 1e-9);
      }
    }
  }
  CHECK(widest > 100.0 * M_PI / 180.0);
  // A ray straight back, and one past where theta_d stops increasing, have no pixel.
  Vec2 uv;
  CHECK_FALSE(tumvi.project_ray(Vec3(0, 0, -1), uv));
  const CameraModel folding(512, 512, Vec4(190, 190, 256, 256), DistortionModel::kEquidistant,
                            Vec4(-0.3, 0.0, 0.0, 0.0));  // theta_d peaks at 1.05 rad
  CHECK_FALSE(folding.project_ray(Vec3(1, 0, 0.2).normalized(), uv));
  Vec3 f;
  CHECK_FALSE(folding.ray(Vec2(511, 511), f));  // theta_d 2.0 rad: beyond the lens's peak
  REQUIRE(folding.ray(Vec2(300, 256), f));
  REQUIRE(folding.project_ray(f, uv));
  CHECK((uv - Vec2(300, 256)).norm() < 1e-9);
  // Radial-tangential: ray() is bearing(), and rays behind do not project.
  REQUIRE(euroc_cam0().model.ray(Vec2(100, 100), f));
  CHECK_FALSE(euroc_cam0().model.project_ray(-f, uv));
}

TEST_CASE("points behind the camera do not project") {
  Vec2 uv;
  CHECK_FALSE(euroc_cam0().model.project(Vec3(0, 0, -1), uv));
  CHECK_FALSE(euroc_cam0().model.project(Vec3(0, 0, 0), uv));
}

TEST_CASE("distortion model names") {
  CHECK(distortion_model_from_string("radial-tangential") == DistortionModel::kRadTan);
  CHECK(distortion_model_from_string("equidistant") == DistortionModel::kEquidistant);
  CHECK_THROWS_AS(distortion_model_from_string("fisheye62"), InputError);
}

// Note: a description of the rig may say the optical axes point along body x; EuRoC's T_BS puts
// them along body z (camera z = third column of R_B_C), with image "down" along body -x.
TEST_CASE("EuRoC rig: stereo baseline about 0.11 m, cameras look along body z") {
  const Pose T_C0_C1 = euroc_cam0().T_B_C.inverse() * euroc_cam1().T_B_C;
  CHECK(T_C0_C1.p.norm() == doctest::Approx(0.110).epsilon(0.01));
  const Vec3 z_B = euroc_cam0().T_B_C.q * Vec3::UnitZ();
  CHECK(z_B.z() > 0.99);
  const Vec3 down_B = euroc_cam0().T_B_C.q * Vec3::UnitY();
  CHECK(down_B.x() < -0.99);
}
