#pragma once
// Dynamic initialization: a closed-form visual-inertial alignment over a short window of
// stereo frames, for sequences that start in motion (in the spirit of Martinelli's closed form
// and OpenVINS's dynamic initializer). With the rotations R_k of the window's body frames
// relative to the first one (B0) integrated from the gyro, and the gravity-free double
// integrals alpha_k of the rotated specific force, the body positions in B0 are
//   p_k = v0 t_k + g0 t_k^2 / 2 + alpha_k,
// and a feature at P_f (in B0) seen at normalized (u, v) by camera c at frame k satisfies
//   (e1 - u e3)^T X = 0, (e2 - v e3)^T X = 0,  X = R_CB R_k^T (P_f - p_k) + p_CB,
// linear in the unknowns v0, g0 and every P_f. The features are eliminated per feature (Schur
// complement), the rows weighted by the inverse depth (so residuals are in normalized
// coordinates), outliers dropped and the fit repeated; then g0 is held at |g| and v0 solved
// again. The stereo baseline makes the scale observable and the accelerometer fixes it, so
// the alignment needs no parallax from motion: it holds at rest too. The gyro bias is taken
// as zero (its sigma init_sigma.bg) and left to the filter.
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "feature_model.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// One frame of the alignment window: per track id, the normalized coordinates in each camera
/// that saw it, and its stereo depth in the left camera where the pair triangulates (used as
/// the first weight only).
struct InitFrame {
  struct Point {
    std::uint64_t id = 0;
    bool seen[2] = {false, false};
    Vec2 m[2] = {Vec2::Zero(), Vec2::Zero()};
    double depth = 0.0;  ///< 0 when the stereo pair does not triangulate
  };
  TimeNs t_ns = 0;
  std::vector<Point> points;  ///< ordered by id
};

/// The window frame of `f`: unprojects the observations and triangulates the stereo pairs.
InitFrame make_init_frame(const FrameObservations& f, const Rig& rig, const InitOptions& cfg);

/// The outcome of one alignment attempt.
struct DynamicInitResult {
  ImuState state;                   ///< at the window's last frame
  TimeNs t_start_ns = 0;            ///< the window's first frame (B0) ...
  Vec3 v_start_W = Vec3::Zero();    ///< ... and the velocity there, in the state's world
  Mat15 P = Mat15::Zero();          ///< initial covariance
  double gravity_norm_error = 0.0;  ///< | |g0 free| - g | / g of the unconstrained fit
  double residual_rms_px = 0.0;     ///< reprojection rms of the constrained fit [px]
  int frames = 0;
  int features = 0;
  int observations = 0;             ///< after outlier removal
};

enum class DynamicInitStatus {
  kOk,
  kShortWindow,     ///< the window spans less than cfg.dynamic_window_s
  kImuIncomplete,   ///< the IMU does not cover the window densely
  kFewFeatures,     ///< fewer than cfg.dynamic_min_features usable features
  kInconsistent,    ///< gravity norm or residuals beyond their bounds
};

/// Aligns the window (oldest first) with the IMU samples. On kOk fills `out`.
DynamicInitStatus dynamic_initialize(const std::deque<InitFrame>& window,
                                     const std::deque<ImuSample>& imu, const Rig& rig,
                                     const InitOptions& cfg, const ImuCalib& calib,
                                     DynamicInitResult& out);

}  // namespace vifault::vio
