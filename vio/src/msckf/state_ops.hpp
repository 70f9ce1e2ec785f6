#pragma once
// State operations of the filter: the only code that changes the size of the state or its
// covariance (as OpenVINS's StateHelper). Clone augmentation and marginalization, landmark
// insertion and removal, covariance propagation, the information-form EKF update with its
// retraction, and the saved copy that a failed frame reverts to. The error state and its
// order are those of state.hpp.
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "feature_model.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// Starts over from x0 with navigation covariance P0: no landmarks, no clones, first estimates
/// x0. The time offset keeps its estimate and its variance (a property of the device, not of
/// the run's start); a state never set has td = 0 with zero variance.
void reset_state(FilterState& s, const ImuState& x0, const Mat15& P0);

/// Sets the time offset and its variance (0: not estimated), uncorrelated with the rest.
void set_time_offset(FilterState& s, double td_s, double var);

/// P <- Phi P Phi^T + Q on the navigation block and Phi P_N: on its correlations (the time
/// offset's included), for the transition Phi and the process noise Q of a propagation
/// interval.
void propagate_covariance(FilterState& s, const Mat15& Phi, const Mat15& Q);

/// Appends a clone of the current body pose (its first estimate too), keyed by the frame stamp
/// t_frame_ns, to the window. Its error is the pose block [dtheta dp] of the IMU state plus
/// J_td dtd (J_td = [R w; v], how the pose moves with the time offset; zero when td is not
/// estimated).
void augment_clone(FilterState& s, TimeNs t_frame_ns, const Eigen::Matrix<double, 6, 1>& J_td);

/// Adds var_bg (var_ba) to the diagonal of the gyro (accel) bias block: extra random walk;
/// var_theta to the orientation block.
void inflate_bias(FilterState& s, double var_bg, double var_ba, double var_theta = 0.0);

/// Removes clone i and its rows and columns (marginalization).
void marginalize_clone(FilterState& s, int i);

/// Called with a candidate landmark's correction df and covariance P_ff; false refuses it.
using LandmarkAcceptFn = std::function<bool(const Eigen::Vector3d&, const Eigen::Matrix3d&)>;

/// Delayed landmark initialization from a feature's range rows (nullspace_project()'s `top`):
/// with r1 = H1 dx_c + R df + n1 and n1 ~ N(0, sigma2 I), df = R^-1 (r1 - H1 dx_c - n1), so the
/// landmark's covariance is P_ff = A P_cc A^T + sigma2 R^-1 R^-T and its correlation with the
/// state P_f: = -A P_c:, A = R^-1 H1, where `cols` are the states of H1's columns. Inserts the
/// three rows and columns at offset `o` (the later states move down by three). Together with
/// the update by the null-space rows this is the joint posterior of state and landmark under
/// a flat landmark prior. Returns false (P unchanged) if something is not finite; the mean
/// correction R^-1 (r1 - H1 dx_c) is written to `df` given the update's dx_c. When `accept` is
/// given it sees (df, P_ff) first, and P is left unchanged if it returns false.
bool insert_landmark(Eigen::MatrixXd& P, const std::vector<int>& cols, const RangeRows& top,
                     double sigma2, Eigen::Index o, const Eigen::VectorXd& dx_c,
                     Eigen::Vector3d& df, const LandmarkAcceptFn& accept = {});

/// Adds landmark `id`, triangulated at p_W before the update, after the landmarks already in
/// the state (insert_landmark() with the columns of the clones `clone_ids`, the update's
/// correction dx_c of those clones); its position and first estimate are p_W + df. False (state
/// unchanged) if refused.
bool add_landmark(FilterState& s, std::uint64_t id, const Vec3& p_W,
                  const std::vector<int>& clone_ids, const RangeRows& top, double sigma2,
                  const Eigen::VectorXd& dx_c, const LandmarkAcceptFn& accept);

/// Removes landmark j and its rows and columns (marginalization).
void remove_landmark(FilterState& s, int j);

/// Scratch storage reused across updates (no heap traffic per frame).
struct UpdateWorkspace {
  Eigen::MatrixXd P_c, R, M, X;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd dx;
};

/// The EKF update in information form for measurements that depend on the states `cols` only
/// (any order, no repeats): J = sum H^T H / sigma2 and b = sum H^T r / sigma2 over those
/// states in that order. dx = P_:c (I + J P_cc)^-1 b and P -= P_:c (I + J P_cc)^-1 J P_c:
/// (push-through identity; no stacked H, no QR). Only the lower triangle of the rank-|cols|
/// downdate is computed and mirrored, so P stays exactly symmetric. Returns dx in ws.dx (zeros
/// if the solve fails) and whether it succeeded.
bool ekf_update_information(Eigen::MatrixXd& P, const std::vector<int>& cols,
                            const Eigen::MatrixXd& J, const Eigen::VectorXd& b,
                            UpdateWorkspace& ws);

/// ekf_update_information() on s.P, then the retraction of its dx onto the state (when it
/// succeeded; ws.dx keeps the correction).
bool update_information(FilterState& s, const std::vector<int>& cols, const Eigen::MatrixXd& J,
                        const Eigen::VectorXd& b, UpdateWorkspace& ws);

/// The retraction: applies an error-state correction dx (size dim()) to the nominal state.
void apply_correction(FilterState& s, const Eigen::VectorXd& dx);

/// x (+) dx and y (-) x for the 15-dim IMU error state (the retraction of apply_correction()
/// and its inverse: imu_boxminus(imu_boxplus(x, d), x) = d).
ImuState imu_boxplus(const ImuState& x, const Vec15& dx);
Vec15 imu_boxminus(const ImuState& y, const ImuState& x);

/// Keeps a copy of the state to revert to (restore_if_not_finite()).
void save_state(const FilterState& s, FilterState& saved);
/// Reverts s to `saved` if anything in s is not finite; true if it did.
bool restore_if_not_finite(FilterState& s, const FilterState& saved);

/// Replaces P by (P + P^T) / 2 in place.
void symmetrize(Eigen::MatrixXd& P);

/// Makes P symmetric and clamps tiny or negative diagonal entries to `min_var`; returns true
/// if something had to be clamped.
bool condition_covariance(Eigen::MatrixXd& P, double min_var = 1e-14);

bool is_finite(const FilterState& s);

}  // namespace vifault::vio
