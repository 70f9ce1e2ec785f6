#pragma once
// Per-frame health of the estimator, written as health.csv.
#include <cstdint>
#include <string>

#include "vifault/core/time.hpp"
#include "vifault/vio/monitor.hpp"

namespace vifault::vio {

enum class Mode {
  kUninitialized,  ///< waiting for rest (static init) or an alignment (dynamic init)
  kVisualInertial, ///< propagated and updated with features
  kImuOnly,        ///< no usable frame: propagated on IMU alone
  kImuFallback,    ///< IMU missing in the interval: constant-velocity fallback used
  kRejected,       ///< frame rejected (out of order / non-finite); pose is the current state
  kLost,           ///< vision lost (no features for lost_after_s): dead reckoning on the IMU
  kReinitializing, ///< lost and re-initializing (state dropped): no pose until it has
};
std::string to_string(Mode m);

/// Bit flags of what happened since the previous frame.
enum HealthFlag : std::uint32_t {
  kFlagImuNonFinite = 1u << 0,      ///< a non-finite or out-of-range IMU sample was rejected
  kFlagImuOutOfOrder = 1u << 1,     ///< an IMU sample older than the last one was rejected
  kFlagImuGap = 1u << 2,            ///< fallback used for an IMU gap
  kFlagFrameOutOfOrder = 1u << 3,   ///< the frame time was not after the previous frame
  kFlagObsNonFinite = 1u << 4,      ///< non-finite / invalid observations dropped
  kFlagCovarianceFixed = 1u << 5,   ///< covariance needed clamping
  kFlagUpdateReverted = 1u << 6,    ///< the update produced non-finite values and was undone
  kFlagDiverged = 1u << 7,          ///< position sigma above the configured limit
  kFlagNoImu = 1u << 8,             ///< no IMU sample at all before this frame
  kFlagForcedInit = 1u << 9,        ///< no rest found within static_init_timeout_s: initialized anyway
  kFlagWaitingForRest = 1u << 10,   ///< not initialized: no rest yet (static) nor an alignment (dynamic)
  kFlagImuSuspect = 1u << 11,       ///< IMU samples left out by the fault monitors (mitigation)
  kFlagDynamicInit = 1u << 12,      ///< initialized at this frame by the visual-inertial alignment
  kFlagLost = 1u << 13,             ///< declared lost at this frame (no vision, gates rejecting, speed, divergence)
  kFlagReinitialized = 1u << 14,    ///< re-initialized at this frame after a loss
  kFlagRecovered = 1u << 15,        ///< vision back after a loss, without re-initializing
  kFlagStillInit = 1u << 16,        ///< started at rest seen by the cameras (the IMU failed the rest test)
};

struct FrameHealth {
  TimeNs t_ns = 0;
  std::int64_t index = 0;
  Mode mode = Mode::kUninitialized;
  std::uint32_t flags = 0;
  int n_obs = 0;             ///< observations received
  int n_tracks = 0;          ///< tracks in the window database
  int n_candidates = 0;      ///< tracks ready for an update
  int n_used = 0;            ///< features used in the update
  int n_gated = 0;           ///< rejected by the chi-square gate
  int n_triangulation_failed = 0;  ///< triangulation refused (parallax, depth)
  int n_reprojection_failed = 0;   ///< triangulated but mean reprojection error too large
  int n_rows = 0;            ///< measurement rows after null-space projection
  int n_slam = 0;            ///< SLAM landmarks in the state after the frame
  int n_slam_used = 0;       ///< SLAM landmarks updated with this frame
  int n_slam_new = 0;        ///< SLAM landmarks initialized with this frame
  int n_slam_gated = 0;      ///< SLAM landmark measurements rejected by the gate
  double innovation_rms_px = 0.0;  ///< rms of the residuals of the used features [px]
  double chi2_mean = 0.0;          ///< mean of chi2 / dof over the used features
  double imu_gap_s = 0.0;          ///< largest IMU spacing in the propagation interval [s]
  double pos_sigma_m = 0.0;        ///< sqrt of the trace of the position covariance [m]
  Verdicts verdicts{};             ///< fault monitors: p and suspected kind per stream
  double td_s = 0.0;               ///< camera-to-IMU time offset used for the frame [s]
  double td_sigma_s = 0.0;         ///< its sigma (0: not estimated) [s]
};

std::string health_csv_header();
std::string health_csv_row(const FrameHealth& h);

}  // namespace vifault::vio
