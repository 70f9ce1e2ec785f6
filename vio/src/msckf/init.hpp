#pragma once
// Initialization of the filter: static (rest detected from the IMU) or from a given state.
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// Statistics of the IMU window ending at t_end_ns and the rest test on them.
struct RestTest {
  int n = 0;                         ///< samples in the window
  Vec3 mean_a_B = Vec3::Zero();      ///< mean specific force [m/s^2]
  Vec3 mean_omega_B = Vec3::Zero();  ///< mean rate [rad/s]
  double accel_ratio = 0.0;          ///< summed sample variance / its bound (<= 1 passes)
  double gyro_ratio = 0.0;
  double gravity_error = 0.0;  ///< | |mean_a_B| - g | / g
  bool enough_samples = false;
  bool at_rest = false;
};

/// The rest test of InitOptions::static_rest_multiple on the samples in
/// [t_end_ns - static_window_s, t_end_ns]. Under rest with white noise of std sigma per axis,
/// (n - 1) * sum_axes s^2 / sigma^2 is chi-square with 3 (n - 1) degrees of freedom; the bound is
/// its 99.9 % quantile (Wilson-Hilferty) with sigma scaled by the multiple. `multiple` infinite
/// lifts the variance tests.
RestTest rest_test(const std::deque<ImuSample>& imu, TimeNs t_end_ns, const InitOptions& cfg,
                   const ImuCalib& calib, double multiple);

/// A rest window in which the gyro ramps: the rest test with the gyro variance taken about a
/// fitted line (3 (n - 2) degrees of freedom). Returns the state as static_initialize does, with
/// the gyro bias the line's value at t_end_ns, and the slope [rad/s^2] in `drift`, if the
/// window passes that test and the slope differs from zero by more than 4 of its sigmas.
std::optional<ImuState> drifting_gyro_initialize(const std::deque<ImuSample>& imu,
                                                 TimeNs t_end_ns, const InitOptions& cfg,
                                                 const ImuCalib& calib, Vec3& drift);

/// Detects rest in the IMU samples ending at t_end_ns (rest_test). Then aligns gravity
/// (roll, pitch from the mean specific force, yaw 0), sets the gyro bias to the mean rate,
/// v = 0, p = 0, ba = 0. Returns nothing if not at rest or too few samples.
std::optional<ImuState> static_initialize(const std::deque<ImuSample>& imu, TimeNs t_end_ns,
                                          const InitOptions& cfg, const ImuCalib& calib);

/// The filter's initialization policy at a frame at t_frame_ns: static_initialize(); if
/// static_init_timeout_s > 0 and the IMU shows no rest that long after the first frame
/// (t_first_frame_ns), the same with the variance tests lifted (`forced` set). With the
/// default timeout 0 it waits for rest. With `gyro_drift` (the fault monitors' mitigation),
/// drifting_gyro_initialize() comes first and sets it (zero without a significant drift).
std::optional<ImuState> initial_state(const std::deque<ImuSample>& imu, TimeNs t_frame_ns,
                                      TimeNs t_first_frame_ns, const InitOptions& cfg,
                                      const ImuCalib& calib, bool& forced,
                                      Vec3* gyro_drift = nullptr);

/// The left camera's tracks at one frame, for the zero-motion test.
struct StillFrame {
  TimeNs t_ns = 0;
  std::vector<std::pair<std::uint64_t, Vec2>> uv;
};
StillFrame make_still_frame(const FrameObservations& f);

/// Whether the tracks stand still over the alignment window (dynamic_window_s, so that it is
/// judged before the alignment could start the filter) ending at t_end_ns: the 90th
/// percentile, over the tracks seen in both its first and its last third, of the distance
/// between their mean pixel positions in the two thirds, at most static_still_max_px over at
/// least static_still_min_features tracks. Needs frames spanning 90 % of the window.
struct StillTest {
  int n = 0;               ///< tracks compared
  double p90_px = 0.0;     ///< the 90th percentile of their displacements [px]
  bool still = false;
};
StillTest still_test(const std::deque<StillFrame>& frames, TimeNs t_end_ns,
                     const InitOptions& cfg);

/// The diagonal initial IMU covariance of the sigmas (yaw about world z).
Mat15 initial_covariance(const InitSigmas& s);

}  // namespace vifault::vio
