// Measurement model: Jacobians vs numeric, triangulation, null-space projection, chi-square
// table and gate (rejects planted outliers, keeps inliers at the nominal rate).
#include <doctest/doctest.h>

#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "numdiff.hpp"
#include "../../vio/src/msckf/feature_model.hpp"
#include "../../vio/src/msckf/state_ops.hpp"
#include "../../vio/src/msckf/triangulation.hpp"
#include "vifault/core/rng.hpp"

using namespace vifault;
using namespace vifault::vio;

namespace {

// Reference forms the filter does not use, to check its faster equivalents against.

/// Mahalanobis distance r^T (H P H^T + sigma^2 I)^-1 r with H compact over `clone_ids`
/// (clones placed after `n_landmarks` landmarks): the chi-square of projected rows, formed
/// directly.
double mahalanobis(const Eigen::MatrixXd& P, const std::vector<int>& clone_ids,
                   const Eigen::MatrixXd& H_x, const Eigen::VectorXd& r, double sigma2,
                   int n_landmarks = 0) {
  const int k = static_cast<int>(clone_ids.size());
  Eigen::MatrixXd Ps(kCloneDim * k, kCloneDim * k);
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b)
      Ps.block<kCloneDim, kCloneDim>(kCloneDim * a, kCloneDim * b) =
          P.block<kCloneDim, kCloneDim>(FilterState::clone_offset(clone_ids[a], n_landmarks),
                                        FilterState::clone_offset(clone_ids[b], n_landmarks));
  // P is stored full and symmetric: two general products are faster than a selfadjoint one.
  const Eigen::MatrixXd T = H_x * Ps;
  Eigen::MatrixXd S(H_x.rows(), H_x.rows());
  S.noalias() = T * H_x.transpose();
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return r.dot(llt.solve(r));
}

/// The textbook EKF update with a stack of measurements of isotropic noise sigma2 (H full
/// width), compressed by QR when there are more rows than states. Returns dx.
Eigen::VectorXd ekf_update(Eigen::MatrixXd& P, Eigen::MatrixXd H, Eigen::VectorXd r,
                           double sigma2) {
  const Eigen::Index n = P.rows();
  if (H.rows() > n) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(H);
    const Eigen::VectorXd qtr = qr.householderQ().transpose() * r;
    H = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>();
    r = qtr.head(n);
  }
  const Eigen::MatrixXd PHt = P * H.transpose();
  Eigen::MatrixXd S = H * PHt;
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) return Eigen::VectorXd::Zero(n);
  const Eigen::MatrixXd Kt = llt.solve(PHt.transpose());  // S^-1 H P
  P.noalias() -= PHt * Kt;
  return Kt.transpose() * r;
}

/// ekf_update_information() over the last J.rows() states (the clones). Returns dx.
Eigen::VectorXd ekf_update_information(Eigen::MatrixXd& P, const Eigen::MatrixXd& J,
                                       const Eigen::VectorXd& b) {
  const int n = static_cast<int>(P.rows()), nc = static_cast<int>(J.rows());
  std::vector<int> cols(static_cast<std::size_t>(nc));
  for (int k = 0; k < nc; ++k) cols[static_cast<std::size_t>(k)] = n - nc + k;
  UpdateWorkspace ws;
  ekf_update_information(P, cols, J, b, ws);
  return ws.dx;
}

/// Triangulation with the filter's solver constants and the given limits.
TriangulationOptions tri_options(int iterations, double min_depth_m, double max_depth_m,
                                 double max_condition) {
  TriangulationOptions o;
  o.iterations = iterations;
  o.min_depth_m = min_depth_m;
  o.max_depth_m = max_depth_m;
  o.max_condition = max_condition;
  return o;
}

Vec3 rand3(Rng& r, double s) { return s * Vec3(r.gaussian(), r.gaussian(), r.gaussian()); }

/// Clones moving sideways and forward, all looking at a point about 4 m ahead (body +x is up,
/// cameras look along body +z in the EuRoC rig).
std::vector<Clone> make_clones(int n, Rng& rng) {
  const Mat3 R0 = (Mat3() << 0, 0, 1, 0, -1, 0, 1, 0, 0).finished();
  std::vector<Clone> c(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    auto& k = c[static_cast<std::size_t>(i)];
    k.t_ns = i;
    k.q_W_B = Quat(R0 * so3_exp(rand3(rng, 0.05)));
    k.p_W_B = Vec3(0.05 * i, 0.08 * i, 1.6) + rand3(rng, 0.01);
    k.q_fej = k.q_W_B;
    k.p_fej = k.p_W_B;
  }
  return c;
}

std::vector<WindowObservation> observe(const std::vector<Clone>& c, const Rig& rig, const Vec3& p_W,
                                       double sigma, Rng& rng) {
  std::vector<WindowObservation> obs;
  for (std::size_t i = 0; i < c.size(); ++i) {
    for (int cam = 0; cam < 2; ++cam) {
      const Vec3 p_C = rig.T_C_B[cam] * (c[i].q_W_B.conjugate() * (p_W - c[i].p_W_B));
      WindowObservation o;
      o.clone = static_cast<int>(i);
      o.cam = cam;
      REQUIRE(rig.cam[cam].model.project(p_C, o.uv));
      o.uv += Vec2(rng.gaussian(), rng.gaussian()) * sigma;
      REQUIRE(rig.cam[cam].model.unproject(o.uv, o.m));
      obs.push_back(o);
    }
  }
  return obs;
}

}  // namespace

TEST_CASE("feature Jacobians match central differences") {
  Rng rng(5);
  const Rig rig;
  auto clones = make_clones(4, rng);
  const Vec3 p_W(5.0, 0.5, 1.9);
  const auto obs = observe(clones, rig, p_W, 0.0, rng);
  std::vector<int> ids;
  Eigen::MatrixXd Hx, Hf;
  Eigen::VectorXd r0;
  REQUIRE(feature_jacobian(clones, rig, obs, p_W, false, ids, Hx, Hf, r0));
  REQUIRE(ids.size() == 4);
  const double eps = 1e-6;
  // d r / d x = -H: the numeric Jacobian of -r.
  auto minus_r = [&](const std::vector<Clone>& c, const Vec3& p) -> Eigen::VectorXd {
    std::vector<int> i2;
    Eigen::MatrixXd a, b;
    Eigen::VectorXd r;
    REQUIRE(feature_jacobian(c, rig, obs, p, false, i2, a, b, r));
    return -r;
  };
  for (int k = 0; k < 4; ++k) {
    // Clone k rotated by d[0..2] (left), moved by d[3..5].
    const Eigen::MatrixXd num = test::central_difference(
        [&](const Eigen::VectorXd& d) {
          auto moved = clones;
          moved[k].q_W_B = quat_exp(Vec3(d.head<3>())) * moved[k].q_W_B;
          moved[k].p_W_B += d.tail<3>();
          moved[k].q_fej = moved[k].q_W_B;
          moved[k].p_fej = moved[k].p_W_B;
          return minus_r(moved, p_W);
        },
        6, eps);
    for (int j = 0; j < 6; ++j)
      CHECK((num.col(j) - Hx.col(6 * k + j)).cwiseAbs().maxCoeff() < 1e-4);  // pixels per rad / m
  }
  const Eigen::MatrixXd num_f = test::central_difference(
      [&](const Eigen::VectorXd& d) { return minus_r(clones, p_W + Vec3(d)); }, 3, eps);
  for (int j = 0; j < 3; ++j) CHECK((num_f.col(j) - Hf.col(j)).cwiseAbs().maxCoeff() < 1e-4);
}

TEST_CASE("triangulation recovers the landmark") {
  Rng rng(7);
  const Rig rig;
  const auto clones = make_clones(6, rng);
  const Vec3 p_W(6.0, -0.8, 2.4);
  const TriangulationOptions opt = tri_options(10, 0.2, 60, 1e4);
  Vec3 est;
  auto obs = observe(clones, rig, p_W, 0.0, rng);
  REQUIRE(triangulate(clones, rig, obs, opt, est) == TriangulationStatus::kOk);
  CHECK((est - p_W).norm() < 1e-8);
  // With 1 px noise at 6 m and ~0.5 m baseline the error is centimetres.
  obs = observe(clones, rig, p_W, 1.0, rng);
  REQUIRE(triangulate(clones, rig, obs, opt, est) == TriangulationStatus::kOk);
  CHECK((est - p_W).norm() < 0.3);
  // Too few views or a single ray: refused, never a crash.
  std::vector<WindowObservation> one(obs.begin(), obs.begin() + 1);
  CHECK(triangulate(clones, rig, one, opt, est) == TriangulationStatus::kTooFewViews);
  std::vector<WindowObservation> same{obs[0], obs[0]};
  CHECK(triangulate(clones, rig, same, opt, est) != TriangulationStatus::kOk);
}

TEST_CASE("null-space projection removes the landmark dependence exactly") {
  Rng rng(9);
  const Rig rig;
  const auto clones = make_clones(5, rng);
  const Vec3 p_W(4.0, 1.0, 1.2);
  const auto obs = observe(clones, rig, p_W, 0.0, rng);
  std::vector<int> ids;
  Eigen::MatrixXd Hx, Hf;
  Eigen::VectorXd r;
  REQUIRE(feature_jacobian(clones, rig, obs, p_W, false, ids, Hx, Hf, r));
  const Eigen::Index m = Hf.rows();
  // Project H_f itself as if it were H_x: the result must vanish.
  Eigen::MatrixXd Hf1 = Hf, Hf2 = Hf;
  Eigen::VectorXd dummy = Eigen::VectorXd::Zero(m);
  nullspace_project(Hf1, Hf2, dummy);
  CHECK(Hf2.rows() == m - 3);
  CHECK(Hf2.cwiseAbs().maxCoeff() < 1e-9 * Hf.cwiseAbs().maxCoeff());
  // The projection is an isometry on the complement: projected identity has orthonormal rows.
  Eigen::MatrixXd Hf3 = Hf;
  Eigen::MatrixXd I = Eigen::MatrixXd::Identity(m, m);
  dummy = Eigen::VectorXd::Zero(m);
  nullspace_project(Hf3, I, dummy);
  CHECK((I * I.transpose() - Eigen::MatrixXd::Identity(m - 3, m - 3)).cwiseAbs().maxCoeff() <
        1e-12);
  CHECK((I * Hf).cwiseAbs().maxCoeff() < 1e-9 * Hf.cwiseAbs().maxCoeff());
}

TEST_CASE("chi-square 95% quantiles") {
  CHECK(chi2_95(1) == doctest::Approx(3.841).epsilon(1e-3));
  CHECK(chi2_95(10) == doctest::Approx(18.307).epsilon(1e-3));
  CHECK(chi2_95(30) == doctest::Approx(43.773).epsilon(1e-3));
  // Wilson-Hilferty beyond the table (exact values from R's qchisq).
  CHECK(chi2_95(31) == doctest::Approx(44.985).epsilon(1e-3));
  CHECK(chi2_95(41) == doctest::Approx(56.942).epsilon(1e-3));
  CHECK(chi2_95(100) == doctest::Approx(124.342).epsilon(1e-3));
}

TEST_CASE("chi-square gate keeps ~95% of inliers and rejects planted outliers") {
  Rng rng(13);
  const Rig rig;
  const int nc = 8;
  const double sig_th = 2e-3, sig_p = 0.01, sigma_px = 1.0;
  const int n_feat = 400;
  int in_rejected = 0, out_rejected = 0, tested_in = 0, tested_out = 0;
  for (int f = 0; f < n_feat; ++f) {
    const auto truth = make_clones(nc, rng);
    // Estimates: truth perturbed with the covariance the filter will be told.
    auto est = truth;
    for (auto& c : est) {
      c.q_W_B = quat_exp(rand3(rng, sig_th)) * c.q_W_B;
      c.p_W_B += rand3(rng, sig_p);
      c.q_fej = c.q_W_B;
      c.p_fej = c.p_W_B;
    }
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(kImuDim + 6 * nc, kImuDim + 6 * nc);
    P.diagonal().head(kImuDim).setConstant(1.0);
    for (int i = 0; i < nc; ++i) {
      const int o = FilterState::clone_offset(i, 0);
      P.diagonal().segment<3>(o).setConstant(sig_th * sig_th);
      P.diagonal().segment<3>(o + 3).setConstant(sig_p * sig_p);
    }
    const Vec3 p_W(4.0 + rng.uniform(0, 4), rng.uniform(-1.5, 1.5), rng.uniform(0.5, 2.5));
    const bool outlier = f % 2 == 1;
    auto obs = observe(truth, rig, p_W, sigma_px, rng);
    if (outlier) {  // a mismatch in one frame: 12 px off
      obs[6].uv += Vec2(12.0, -5.0);
      REQUIRE(rig.cam[obs[6].cam].model.unproject(obs[6].uv, obs[6].m));
    }
    Vec3 p_est;
    if (triangulate(est, rig, obs, tri_options(10, 0.2, 60, 1e4), p_est) !=
        TriangulationStatus::kOk)
      continue;
    std::vector<int> ids;
    Eigen::MatrixXd Hx, Hf;
    Eigen::VectorXd r;
    REQUIRE(feature_jacobian(est, rig, obs, p_est, true, ids, Hx, Hf, r));
    nullspace_project(Hf, Hx, r);
    const double chi2 = mahalanobis(P, ids, Hx, r, sigma_px * sigma_px);
    const bool rej = chi2 > chi2_95(static_cast<int>(r.size()));
    (outlier ? tested_out : tested_in)++;
    (outlier ? out_rejected : in_rejected) += rej;
  }
  REQUIRE(tested_in > 150);
  REQUIRE(tested_out > 150);
  const double fa = static_cast<double>(in_rejected) / tested_in;
  // Binomial(200, 0.05): std 1.5%; allow for linearization effects.
  CHECK(fa > 0.01);
  CHECK(fa < 0.10);
  CHECK(static_cast<double>(out_rejected) / tested_out > 0.95);
}

TEST_CASE("information-form update equals the stacked QR update") {
  // Random SPD covariance over 15 + 6 * 5 states, measurements on the clone columns only
  // (more rows than states, so ekf_update compresses by QR).
  Rng rng(7);
  const int n = kImuDim + 6 * 5, nc = n - kImuDim, m = 120;
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = 0.1 * rng.gaussian();
  const Eigen::MatrixXd P0 = A * A.transpose() + 1e-3 * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
  Eigen::VectorXd r(m);
  for (int i = 0; i < m; ++i) {
    for (int j = kImuDim; j < n; ++j) H(i, j) = 50.0 * rng.gaussian();
    r(i) = rng.gaussian();
  }
  const double sigma2 = 0.7;
  Eigen::MatrixXd P_qr = P0, P_inf = P0;
  const Eigen::VectorXd dx_qr = ekf_update(P_qr, H, r, sigma2);
  const Eigen::MatrixXd Hc = H.rightCols(nc);
  const Eigen::MatrixXd J = Hc.transpose() * Hc / sigma2;
  const Eigen::VectorXd b = Hc.transpose() * r / sigma2;
  const Eigen::VectorXd dx_inf = ekf_update_information(P_inf, J, b);
  // Both are exact algebra; agreement to ~1e-9 relative of the prior scale.
  CHECK((dx_inf - dx_qr).cwiseAbs().maxCoeff() < 1e-9 * (1.0 + dx_qr.cwiseAbs().maxCoeff()));
  CHECK((P_inf - P_qr).cwiseAbs().maxCoeff() < 1e-9 * P0.cwiseAbs().maxCoeff());
  CHECK((P_inf - P_inf.transpose()).cwiseAbs().maxCoeff() == 0.0);
}

namespace {

/// Random SPD matrix of size n with entries of scale s.
Eigen::MatrixXd random_spd(int n, double s, Rng& rng) {
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = s * rng.gaussian();
  return A * A.transpose() / n + 1e-3 * s * s * Eigen::MatrixXd::Identity(n, n);
}

/// A noisy feature seen from perturbed clones: H_x, H_f, r as feature_jacobian() gives them.
struct FeatureCase {
  std::vector<WindowObservation> obs;
  std::vector<int> ids;
  Eigen::MatrixXd Hx, Hf;
  Eigen::VectorXd r;
};

FeatureCase noisy_feature(Rng& rng, int n_clones) {
  const Rig rig;
  const auto truth = make_clones(n_clones, rng);
  auto est = truth;
  for (auto& c : est) {
    c.q_W_B = quat_exp(rand3(rng, 2e-3)) * c.q_W_B;
    c.p_W_B += rand3(rng, 0.01);
    c.q_fej = quat_exp(rand3(rng, 1e-3)) * c.q_W_B;  // first estimates differ a little
    c.p_fej = c.p_W_B + rand3(rng, 0.005);
  }
  const Vec3 p_W(4.5, 0.3, 1.8);
  FeatureCase f;
  f.obs = observe(truth, rig, p_W, 1.0, rng);
  f.obs.erase(f.obs.begin() + 3);  // one clone seen by one camera only
  Vec3 p_est;
  REQUIRE(triangulate(est, rig, f.obs, tri_options(10, 0.2, 60, 1e5), p_est) ==
          TriangulationStatus::kOk);
  REQUIRE(feature_jacobian(est, rig, f.obs, p_est, true, f.ids, f.Hx, f.Hf, f.r));
  return f;
}

}  // namespace

TEST_CASE("projection-free chi-square and information equal the null-space-projected ones") {
  Rng rng(21);
  const int nc = 7, n_landmarks = 2;
  const int n = kImuDim + kLandmarkDim * n_landmarks + kCloneDim * nc;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::MatrixXd P = random_spd(n, 0.01, rng);
    FeatureCase f = noisy_feature(rng, nc);
    const double sigma2 = 1.3;
    const double chi2_fast = feature_chi2(P, f.obs, f.ids, f.Hx, f.Hf, f.r, sigma2, n_landmarks);
    Eigen::MatrixXd Jf;
    Eigen::VectorXd bf;
    REQUIRE(projected_information(f.obs, f.ids, f.Hx, f.Hf, f.r, Jf, bf));
    Eigen::MatrixXd Hx = f.Hx, Hf = f.Hf;
    Eigen::VectorXd r = f.r;
    nullspace_project(Hf, Hx, r);
    const double chi2_ref = mahalanobis(P, f.ids, Hx, r, sigma2, n_landmarks);
    CHECK(chi2_fast == doctest::Approx(chi2_ref).epsilon(1e-8));
    const Eigen::MatrixXd J_ref = Hx.transpose() * Hx;
    const Eigen::VectorXd b_ref = Hx.transpose() * r;
    CHECK((Jf - J_ref).cwiseAbs().maxCoeff() < 1e-8 * J_ref.cwiseAbs().maxCoeff());
    CHECK((bf - b_ref).cwiseAbs().maxCoeff() < 1e-8 * (1.0 + b_ref.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("information-form update over a subset of states equals the stacked update") {
  Rng rng(23);
  const int n = 40, m = 30;
  const std::vector<int> cols = {17, 18, 19, 3, 4, 30, 31, 32, 33, 34, 35};  // any order
  const Eigen::MatrixXd P0 = random_spd(n, 0.1, rng);
  Eigen::MatrixXd Hc(m, static_cast<int>(cols.size()));
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < Hc.cols(); ++k) Hc(i, k) = rng.gaussian();
  Eigen::VectorXd r(m);
  for (int i = 0; i < m; ++i) r(i) = rng.gaussian();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
  for (int k = 0; k < Hc.cols(); ++k) H.col(cols[static_cast<std::size_t>(k)]) = Hc.col(k);
  const double sigma2 = 0.4;
  Eigen::MatrixXd P_ref = P0, P_inf = P0;
  const Eigen::VectorXd dx_ref = ekf_update(P_ref, H, r, sigma2);
  UpdateWorkspace ws;
  REQUIRE(ekf_update_information(P_inf, cols, Hc.transpose() * Hc / sigma2,
                                 Hc.transpose() * r / sigma2, ws));
  CHECK((ws.dx - dx_ref).cwiseAbs().maxCoeff() < 1e-9 * (1.0 + dx_ref.cwiseAbs().maxCoeff()));
  CHECK((P_inf - P_ref).cwiseAbs().maxCoeff() < 1e-9 * P0.cwiseAbs().maxCoeff());
  CHECK((P_inf - P_inf.transpose()).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("delayed landmark initialization equals the joint update with a flat landmark prior") {
  // Linear-Gaussian check: state x (IMU + clones) with prior P0, landmark f unknown,
  // measurement r = H_x dx + H_f df + n. Reference: f appended with a huge prior, one stacked
  // update. Filter: null-space rows update x, then insert_landmark() from the range rows.
  Rng rng(29);
  const int nc = 6, n = kImuDim + kCloneDim * nc;
  FeatureCase f = noisy_feature(rng, nc);
  const int m = static_cast<int>(f.r.size());
  const double sigma2 = 1.0;
  const Eigen::MatrixXd P0 = random_spd(n, 0.01, rng);
  std::vector<int> cols;
  for (int id : f.ids)
    for (int k = 0; k < kCloneDim; ++k) cols.push_back(FilterState::clone_offset(id, 0) + k);
  // Reference over [x, f] (f last) in information form: the flat prior adds no information
  // on f; posterior covariance = inverse of the information, mean = covariance * H^T r / s2.
  Eigen::MatrixXd Hj = Eigen::MatrixXd::Zero(m, n + 3);
  for (std::size_t k = 0; k < cols.size(); ++k) Hj.col(cols[k]) = f.Hx.col(static_cast<int>(k));
  Hj.rightCols<3>() = f.Hf;
  Eigen::MatrixXd I = Hj.transpose() * Hj / sigma2;
  I.topLeftCorner(n, n) += P0.inverse();
  const Eigen::MatrixXd Pj = I.inverse();
  const Eigen::VectorXd dx_ref = Pj * (Hj.transpose() * f.r / sigma2);
  // Filter: null-space rows, then the landmark from the range rows.
  Eigen::MatrixXd Jf;
  Eigen::VectorXd bf;
  REQUIRE(projected_information(f.obs, f.ids, f.Hx, f.Hf, f.r, Jf, bf));
  Eigen::MatrixXd P = P0;
  UpdateWorkspace ws;
  REQUIRE(ekf_update_information(P, cols, Jf / sigma2, bf / sigma2, ws));
  Eigen::MatrixXd Hx = f.Hx, Hf = f.Hf;
  Eigen::VectorXd r = f.r;
  RangeRows top;
  nullspace_project(Hf, Hx, r, &top);
  Eigen::VectorXd dx_c(static_cast<int>(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) dx_c(static_cast<int>(k)) = ws.dx(cols[k]);
  Eigen::Vector3d df;
  REQUIRE(insert_landmark(P, cols, top, sigma2, n, dx_c, df));
  REQUIRE(P.rows() == n + 3);
  const double tol = 1e-7;
  CHECK((ws.dx - dx_ref.head(n)).cwiseAbs().maxCoeff() <
        tol * (1.0 + dx_ref.head(n).cwiseAbs().maxCoeff()));
  CHECK((df - dx_ref.tail<3>()).cwiseAbs().maxCoeff() <
        tol * (1.0 + dx_ref.tail<3>().cwiseAbs().maxCoeff()));
  CHECK((P - Pj).cwiseAbs().maxCoeff() < tol * Pj.cwiseAbs().maxCoeff());
}

TEST_CASE("insert_landmark in the middle of the state equals insertion at the end, permuted") {
  // The filter inserts landmarks before the clones (offset < dim); the joint test above
  // inserts at the end. Same inputs, both offsets: the matrices must be permutations of each
  // other exactly, and a refusing predicate must leave P untouched.
  Rng rng(31);
  const int nc = 5, n = kImuDim + kLandmarkDim + kCloneDim * nc;  // one landmark already in
  FeatureCase f = noisy_feature(rng, nc);
  const Eigen::MatrixXd P0 = random_spd(n, 0.01, rng);
  std::vector<int> cols;
  for (int id : f.ids)
    for (int k = 0; k < kCloneDim; ++k) cols.push_back(FilterState::clone_offset(id, 1) + k);
  Eigen::MatrixXd Hx = f.Hx, Hf = f.Hf;
  Eigen::VectorXd r = f.r;
  RangeRows top;
  nullspace_project(Hf, Hx, r, &top);
  Eigen::VectorXd dx_c(static_cast<int>(cols.size()));
  for (int k = 0; k < dx_c.size(); ++k) dx_c(k) = 1e-3 * rng.gaussian();
  const int o = FilterState::landmark_offset(1);  // after the existing landmark
  Eigen::MatrixXd P_mid = P0, P_end = P0;
  Eigen::Vector3d df_mid, df_end;
  REQUIRE(insert_landmark(P_mid, cols, top, 1.0, o, dx_c, df_mid));
  REQUIRE(insert_landmark(P_end, cols, top, 1.0, n, dx_c, df_end));
  CHECK(df_mid == df_end);
  // Index map from the middle layout to the end layout.
  std::vector<int> to_end(static_cast<std::size_t>(n + 3));
  for (int i = 0; i < n + 3; ++i)
    to_end[static_cast<std::size_t>(i)] = i < o ? i : (i < o + 3 ? n + (i - o) : i - 3);
  double max_diff = 0.0;
  for (int i = 0; i < n + 3; ++i)
    for (int j = 0; j < n + 3; ++j)
      max_diff =
          std::max(max_diff, std::abs(P_mid(i, j) - P_end(to_end[static_cast<std::size_t>(i)],
                                                          to_end[static_cast<std::size_t>(j)])));
  CHECK(max_diff == 0.0);
  // A refusing predicate: P stays as it was, and the predicate saw the same df.
  Eigen::MatrixXd P_ref = P0;
  Eigen::Vector3d seen = Eigen::Vector3d::Zero();
  Eigen::Vector3d df;
  CHECK_FALSE(insert_landmark(P_ref, cols, top, 1.0, o, dx_c, df,
                              [&](const Eigen::Vector3d& d, const Eigen::Matrix3d&) {
                                seen = d;
                                return false;
                              }));
  CHECK(P_ref.rows() == n);
  CHECK((P_ref - P0).cwiseAbs().maxCoeff() == 0.0);
  CHECK(seen == df_mid);
}
