#pragma once
// Initialization of the filter: static (rest detected from the IMU) or from a given state.
#include <deque>
#include <optional>

#include "vifault/core/imu.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// Detects rest in the IMU samples ending at t_end_ns (window cfg.static_window_s): the accel
/// and gyro standard deviations over the window below the thresholds. Then aligns gravity
/// (roll, pitch from the mean specific force, yaw 0), sets the gyro bias to the mean rate,
/// v = 0, p = 0, ba = 0. Returns nothing if not at rest or too few samples.
std::optional<ImuState> static_initialize(const std::deque<ImuSample>& imu, TimeNs t_end_ns,
                                          const MsckfConfig& cfg, double imu_rate_hz);

/// The filter's initialization policy at a frame at t_frame_ns: static_initialize(); if the IMU
/// shows no rest static_init_timeout_s after the first frame (t_first_frame_ns), the same with
/// the rest thresholds lifted (`forced` set): a real device must start anyway.
std::optional<ImuState> initial_state(const std::deque<ImuSample>& imu, TimeNs t_frame_ns,
                                      TimeNs t_first_frame_ns, const MsckfConfig& cfg,
                                      double imu_rate_hz, bool& forced);

/// The diagonal initial IMU covariance of the sigmas (yaw about world z).
Mat15 initial_covariance(const InitSigmas& s);

}  // namespace vifault::vio
