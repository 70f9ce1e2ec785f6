#pragma once
// MSCKF measurement update pieces: triangulation, feature Jacobians, left null-space
// projection, chi-square gate, measurement compression.
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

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

enum class TriangulationStatus { kOk, kTooFewViews, kIllConditioned, kBadDepth, kLargeError };

/// Multi-view triangulation: linear initial guess from the bearings, then Gauss-Newton on the
/// inverse depth (alpha, beta, rho) in the first observation's camera, on normalized
/// coordinates. Clone poses are the current estimates.
TriangulationStatus triangulate(const std::vector<Clone>& clones, const Rig& rig,
                                const std::vector<WindowObservation>& obs, int iterations,
                                double min_depth_m, double max_depth_m, double max_cond,
                                Vec3& p_W);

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

/// Mahalanobis distance r^T (H P H^T + sigma^2 I)^-1 r with H compact over `clone_ids`
/// (clones placed after `n_landmarks` landmarks).
double mahalanobis(const Eigen::MatrixXd& P, const std::vector<int>& clone_ids,
                   const Eigen::MatrixXd& H_x, const Eigen::VectorXd& r, double sigma2,
                   int n_landmarks = 0);

/// The same chi-square as mahalanobis() after nullspace_project(), computed from the
/// projection's inputs (feature_jacobian()'s H_x, H_f and r, whose rows 2 j, 2 j + 1 touch
/// only the clone of obs[j]): with S = H_x P H_x^T + sigma2 I (block sparse, cheap),
/// chi2 = r^T S^-1 r - u^T (H_f^T S^-1 H_f)^-1 u, u = H_f^T S^-1 r, i.e. the feature
/// marginalized under a flat prior. Several times faster than forming the projected S.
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

/// EKF update with a stack of measurements of isotropic noise sigma2 (H full width, dim()
/// columns). Compresses by QR when there are more rows than columns. Returns dx.
Eigen::VectorXd ekf_update(Eigen::MatrixXd& P, Eigen::MatrixXd H, Eigen::VectorXd r,
                           double sigma2);

/// The same EKF update in information form, for measurements that depend on the last
/// J.rows() states only (the clones): J = H_c^T H_c / sigma2 and b = H_c^T r / sigma2 summed
/// over the measurements. dx = P_:c (I + J P_cc)^-1 b and P -= P_:c (I + J P_cc)^-1 J P_c:
/// (push-through identity; no stacked H, no QR). Returns dx (zeros if the solve fails).
Eigen::VectorXd ekf_update_information(Eigen::MatrixXd& P, const Eigen::MatrixXd& J,
                                       const Eigen::VectorXd& b);

/// Delayed landmark initialization from a feature's range rows (nullspace_project()'s `top`):
/// with r1 = H1 dx_c + R df + n1 and n1 ~ N(0, sigma2 I), df = R^-1 (r1 - H1 dx_c - n1), so the
/// landmark's covariance is P_ff = A P_cc A^T + sigma2 R^-1 R^-T and its correlation with the
/// state P_f: = -A P_c:, A = R^-1 H1, where `cols` are the states of H1's columns. Inserts the
/// three rows and columns at offset `o` (the later states move down by three). Together with
/// the update by the null-space rows this is the joint posterior of state and landmark under
/// a flat landmark prior. Returns false (P unchanged) if something is not finite; the mean
/// correction R^-1 (r1 - H1 dx_c) is written to `df` given the update's dx_c. When `accept` is
/// given it sees (df, P_ff) first, and P is left unchanged if it returns false.
bool insert_landmark(
    Eigen::MatrixXd& P, const std::vector<int>& cols, const RangeRows& top, double sigma2,
    Eigen::Index o, const Eigen::VectorXd& dx_c, Eigen::Vector3d& df,
    const std::function<bool(const Eigen::Vector3d&, const Eigen::Matrix3d&)>& accept = {});

/// Scratch storage reused across updates (no heap traffic per frame).
struct UpdateWorkspace {
  Eigen::MatrixXd P_c, R, M, X;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd dx;
};

/// The information-form update for measurements that depend on the states `cols` only (any
/// order, no repeats): J and b are over those states in that order. Only the lower triangle
/// of the rank-|cols| downdate is computed and mirrored, so P stays exactly symmetric.
/// Returns dx in ws.dx (zeros if the solve fails) and whether it succeeded.
bool ekf_update_information(Eigen::MatrixXd& P, const std::vector<int>& cols,
                            const Eigen::MatrixXd& J, const Eigen::VectorXd& b,
                            UpdateWorkspace& ws);

}  // namespace vifault::vio
