#pragma once
// The measurement model of a feature seen from the window: the stereo rig, residuals and
// Jacobians in distorted pixels, the left null-space projection, the chi-square gate and the
// information of the projected rows. Shared by the MSCKF and SLAM updaters.
#include <vector>

#include <Eigen/Core>

#include "vifault/core/camera.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// One observation of a feature in the window: clone index, camera, distorted pixel and its
/// undistorted normalized coordinates.
struct WindowObservation {
  int clone = 0;
  int cam = 0;
  Vec2 uv = Vec2::Zero();
  Vec2 m = Vec2::Zero();
};

/// The fixed stereo rig.
struct Rig {
  CameraCalib cam[2];
  Pose T_C_B[2];  ///< inverse extrinsics
  explicit Rig(const CameraCalib& c0 = euroc_cam0(), const CameraCalib& c1 = euroc_cam1());
};

/// One observation of a point from a clone: residual r = uv - h(clone, p_W) at the current
/// estimates, and its Jacobian rows w.r.t. the clone's [dtheta dp] (H_c) and the point (H_f),
/// linearized at the clone's first estimate when `fej` and at the point `p_lin`. False if the
/// point is behind the camera.
bool observation_jacobian(const Clone& c, const Rig& rig, int cam, const Vec2& uv,
                          const Vec3& p_W, const Vec3& p_lin, bool fej,
                          Eigen::Matrix<double, 2, 6>& H_c, Eigen::Matrix<double, 2, 3>& H_f,
                          Vec2& r);

/// Residual r = uv - h(x, p_W) (size 2 n), the Jacobian w.r.t. the clones observed (compact:
/// columns 6 k .. 6 k + 5 for clones[k] in `clone_ids`) and w.r.t. p_W. Uses the first
/// estimates of the clones when `fej`. Returns false if the point is behind a camera.
bool feature_jacobian(const std::vector<Clone>& clones, const Rig& rig,
                      const std::vector<WindowObservation>& obs, const Vec3& p_W, bool fej,
                      std::vector<int>& clone_ids, Eigen::MatrixXd& H_x, Eigen::MatrixXd& H_f,
                      Eigen::VectorXd& r);

/// Left null-space projection: with H_f = Q [R; 0], replaces (H_x, r) by the rows of Q^T
/// [H_x r] orthogonal to the range of H_f (2 n - 3 rows). Noise stays isotropic. When `top`
/// is given it receives the first three rows, the ones that depend on the feature:
/// Q_1^T r = top_H_x dx + R df + noise (used to initialize a SLAM landmark).
struct RangeRows {
  Eigen::MatrixXd H_x;  ///< 3 x H_x.cols()
  Eigen::Matrix3d R;    ///< upper triangular
  Eigen::Vector3d r;
};
void nullspace_project(Eigen::MatrixXd& H_f, Eigen::MatrixXd& H_x, Eigen::VectorXd& r,
                       RangeRows* top = nullptr);

/// 95% quantile of the chi-square distribution with `dof` degrees of freedom: exact table up to
/// 30, Wilson-Hilferty above (relative error < 0.1%).
double chi2_95(int dof);

/// The chi-square r_o^T (H_o P H_o^T + sigma2 I)^-1 r_o of the rows nullspace_project()
/// keeps, computed from the projection's inputs (feature_jacobian()'s H_x, H_f and r, whose
/// rows 2 j, 2 j + 1 touch only the clone of obs[j]): with S = H_x P H_x^T + sigma2 I (block
/// sparse, cheap), chi2 = r^T S^-1 r - u^T (H_f^T S^-1 H_f)^-1 u, u = H_f^T S^-1 r, i.e. the
/// feature marginalized under a flat prior. Several times faster than forming the projected S.
double feature_chi2(const Eigen::MatrixXd& P, const std::vector<WindowObservation>& obs,
                    const std::vector<int>& clone_ids, const Eigen::MatrixXd& H_x,
                    const Eigen::MatrixXd& H_f, const Eigen::VectorXd& r, double sigma2,
                    int n_landmarks = 0);

/// The information of a feature's null-space-projected measurement (what the rows kept by
/// nullspace_project() carry), from feature_jacobian()'s block-sparse H_x, H_f and r without
/// projecting: with Pi the orthogonal projector onto the range of H_f,
/// J_f = H_x^T (I - Pi) H_x and b_f = H_x^T (I - Pi) r, compact over clone_ids (6 k square),
/// not yet divided by the pixel variance. Equal to H_o^T H_o and H_o^T r_o of the projected
/// rows (Q_2 Q_2^T = I - Pi) at a fraction of the cost. False if H_f is rank deficient.
bool projected_information(const std::vector<WindowObservation>& obs,
                           const std::vector<int>& clone_ids, const Eigen::MatrixXd& H_x,
                           const Eigen::MatrixXd& H_f, const Eigen::VectorXd& r,
                           Eigen::MatrixXd& J_f, Eigen::VectorXd& b_f);

}  // namespace vifault::vio
