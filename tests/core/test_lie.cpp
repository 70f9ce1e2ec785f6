#include <doctest/doctest.h>

#include "numdiff.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/rng.hpp"

using namespace vifault;

TEST_CASE("so3 exp/log round trip, including small and near-pi angles") {
  Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    Vec3 phi(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const double scale = (i % 4 == 0) ? 1e-9 : (i % 4 == 1 ? 3.1 / phi.norm() : 1.0);
    phi *= scale;
    if (phi.norm() >= M_PI) continue;
    CHECK((so3_log(so3_exp(phi)) - phi).norm() < 1e-9);
    CHECK((quat_exp(phi).toRotationMatrix() - so3_exp(phi)).norm() < 1e-12);
  }
}

TEST_CASE("right Jacobian: Exp(phi + d) ~= Exp(phi) Exp(Jr d), and Jr^-1 inverts it") {
  Rng rng(2);
  for (int i = 0; i < 50; ++i) {
    const Vec3 phi(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const Mat3 Jr = so3_right_jacobian(phi);
    CHECK((Jr * so3_right_jacobian_inv(phi) - Mat3::Identity()).norm() < 1e-9);
    const Eigen::MatrixXd Jnum = test::central_difference(
        [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
          return so3_log(so3_exp(phi).transpose() * so3_exp(phi + Vec3(d)));
        },
        3, 1e-6);
    CHECK((Jnum - Jr).norm() < 1e-6);
  }
}

TEST_CASE("se3 exp/log round trip, composition and inverse") {
  Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    Vec6 xi;
    for (int k = 0; k < 6; ++k) xi[k] = rng.gaussian();
    if (xi.tail<3>().norm() >= M_PI) continue;
    const Pose T = se3_exp(xi);
    CHECK((se3_log(T) - xi).norm() < 1e-9);
    const Pose I = T * T.inverse();
    CHECK(I.p.norm() < 1e-12);
    CHECK(rotation_angle(I.q, Quat::Identity()) < 1e-12);
    const Vec3 x(rng.gaussian(), rng.gaussian(), rng.gaussian());
    CHECK(((T.matrix() * x.homogeneous()).head<3>() - T * x).norm() < 1e-12);
  }
}

TEST_CASE("SE(3) interpolation hits the ends and the geodesic midpoint") {
  const Pose A(quat_exp(Vec3(0.1, 0.2, 0.3)), Vec3(1, 2, 3));
  const Pose B(quat_exp(Vec3(-0.3, 0.5, 0.1)), Vec3(-1, 0, 4));
  CHECK((interpolate(A, B, 0.0).p - A.p).norm() < 1e-12);
  CHECK((interpolate(A, B, 1.0).p - B.p).norm() < 1e-9);
  CHECK(rotation_angle(interpolate(A, B, 1.0).q, B.q) < 1e-9);
  const Pose M = interpolate(A, B, 0.5);
  // Midpoint is equidistant on the group: Log(A^-1 M) == Log(M^-1 B).
  CHECK((se3_log(A.inverse() * M) - se3_log(M.inverse() * B)).norm() < 1e-9);
}
