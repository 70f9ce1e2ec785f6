#pragma once
// Configuration of the MSCKF backend: JSON struct with in-class defaults, strict parsing and
// validation (every problem listed).
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/vio/monitor.hpp"

namespace vifault::vio {

/// Which initializer starts the filter (MsckfConfig::init_policy).
enum class InitPolicy {
  kStatic,   ///< rest detection only
  kDynamic,  ///< the visual-inertial alignment of dynamic_init.hpp only
  kAuto,     ///< static while the IMU looks at rest, the alignment when it does not
};
/// "static", "dynamic", "auto".
const char* to_string(InitPolicy p);

/// Initial standard deviations of the IMU state (yaw about world z).
struct InitSigmas {
  double rollpitch;  ///< [rad]
  double yaw;        ///< [rad]
  double pos;        ///< [m]
  double vel;        ///< [m/s]
  double bg;         ///< [rad/s]
  double ba;         ///< [m/s^2]
};

struct MsckfConfig {
  // Sliding window and measurement model.
  /// Cloned poses kept in the window. 13 rather than OpenVINS's 11: lower ATE at little cost
  /// with the landmarks. 20 lower the ATE on simulated tracks further (with the near-zero
  /// given_init_sigma: under 1 cm on 59 of 60 runs, 13: 55) but raise it on rendered images
  /// (mean of 5 seeds 13.3 mm, 13: 10.2 mm), whose KLT tracks carry correlated errors.
  /// This is the count at 20 Hz: unless a config gives the key, app::run_sequence scales it
  /// with the camera rate to keep the window's 0.65 s (clones_for_rate).
  int max_clones = 13;
  bool max_clones_given = false;  ///< whether the config gave max_clones (not serialized)
  double sigma_px = 1.0;            ///< pixel noise per coordinate [px]
  double chi2_multiplier = 1.0;     ///< scales the 95% chi-square threshold
  int min_track_clones = 2;         ///< a track needs observations in this many clones
  int max_features_per_update = 60; ///< cap on features used per frame (most observations first)
  double min_depth_m = 0.2;         ///< triangulated depth in the anchor camera [m]
  double max_depth_m = 60.0;
  double max_triangulation_cond = 1e5;   ///< largest condition number of the linear triangulation
  double max_reprojection_px = 6.0;      ///< mean reprojection error after triangulation [px]
  int triangulation_iterations = 8;
  bool fej = true;  ///< first-estimate Jacobians (clones, landmarks and IMU propagation)

  // SLAM landmarks: a track still seen when it has spanned the whole window enters the state
  // (delayed initialization from its window observations) and is updated every frame it is
  // seen; it leaves when not seen in a frame or after failing the gate this many frames in a
  // row.
  int max_slam_landmarks = 20;      ///< 0 disables (pure MSCKF)
  int slam_max_gate_failures = 2;
  /// A candidate enters only if its initial position sigma (sqrt of the covariance trace) is
  /// at most this fraction of its distance from the camera (poor depth stays MSCKF-only).
  double slam_max_relative_sigma = 0.03;

  // IMU handling and faults.
  double imu_noise_scale = 1.0;     ///< multiplies the sensor.yaml noise densities
  double imu_gap_max_s = 0.025;     ///< spacing above which the IMU is considered missing [s]
  double fallback_accel_sigma = 2.0;  ///< constant-velocity fallback [m/s^2/sqrt(Hz)]
  double fallback_gyro_sigma = 0.5;   ///< constant-velocity fallback [rad/s/sqrt(Hz)]
  double max_imu_abs_gyro = 35.0;     ///< samples beyond are rejected [rad/s]
  double max_imu_abs_accel = 160.0;   ///< samples beyond are rejected [m/s^2]

  // Camera-IMU time offset: a frame stamped t_cam was taken at IMU time t_cam + time_offset_s
  // (both cameras; the stereo pair is taken together). estimate_time_offset adds it to the
  // state (state.hpp) with the prior sigma time_offset_sigma_s; the estimate stays within
  // max_time_offset_s of time_offset_s. Off, the configured value is used as known. Mitigation
  // (resilience.mitigation with resilience.estimate_time_offset) switches it on.
  double time_offset_s = 0.0;        ///< [s]
  bool estimate_time_offset = false;
  double time_offset_sigma_s = 0.005;  ///< [s]
  double max_time_offset_s = 0.1;     ///< [s]
  /// A frame's clone informs the offset only when the body turns or moves at least this fast
  /// (a 1 ms offset then moves the view by about 0.05 px) and no IMU fault is suspected.
  double time_offset_min_rate_rad_s = 0.1;
  double time_offset_min_speed_m_s = 0.2;

  // Initialization.
  /// Rest-detection window [s]: the filter initializes at the first frame whose preceding
  /// window of IMU samples passes the rest test (static_initialize), so within a window and a
  /// frame of the start of rest.
  double static_window_s = 1.0;
  /// Rest test, from the rig's noise model (sensor.yaml densities times imu_noise_scale, white
  /// std sigma_c * sqrt(rate)): the window's sample variance summed over the three axes stays
  /// under the 99.9 % chi-square bound of that noise with its std scaled by this multiple, for
  /// the accelerometer and for the gyro, and the mean specific force is within 5 % of g. 3
  /// accepts vibration up to three times the noise model.
  double static_rest_multiple = 3.0;
  /// Rest seen by the cameras (init_policy "auto" only): where the IMU fails the rest test (a
  /// vibrating support) but the left camera's tracks stand still, the filter starts at rest
  /// anyway (gravity from the mean specific force, within 5 % of g; gyro bias from the mean
  /// rate; flag kFlagStillInit). Still: over dynamic_window_s (judged before the alignment
  /// would start the filter, which takes the gyro bias as zero), the 90th percentile of the
  /// tracks' displacements between their mean positions in its first and its last third is at
  /// most this [px] (0 turns the test off), over at least static_still_min_features tracks.
  double static_still_max_px = 2.0;
  int static_still_min_features = 20;
  /// No rest this long after the first frame: initialize anyway ("blind": gravity from the mean
  /// specific force, gyro bias from the mean rate, v = 0, flagged kFlagForcedInit). 0 (the
  /// default) waits for rest, flagging every frame kFlagWaitingForRest: a blind start while
  /// moving sets a wrong velocity that the filter may never recover from.
  double static_init_timeout_s = 0.0;
  /// Which initializer starts the filter: "static" (rest detection only), "dynamic" (the
  /// visual-inertial alignment of dynamic_init.hpp only) or "auto" (static while the IMU looks
  /// at rest, the alignment when it does not).
  InitPolicy init_policy = InitPolicy::kStatic;
  /// Dynamic initialization (dynamic_init.hpp): the alignment window [s] (frames at least this
  /// far apart) ...
  double dynamic_window_s = 0.75;
  /// ... the features in it (seen in at least 3 of its frames; the most observed first) ...
  int dynamic_min_features = 20;
  int dynamic_max_features = 100;
  /// ... observations farther than this from the fit's reprojection are left out [px] ...
  double dynamic_outlier_px = 4.0;
  /// ... and the fit is accepted if the rms reprojection error of the rest (with |g| held) is
  /// at most this [px] and the unconstrained gravity's norm within this fraction of g.
  double dynamic_max_residual_px = 3.0;
  double dynamic_max_gravity_error = 0.05;
  /// Floors of the initial sigmas the fit gives (roll/pitch [rad], velocity [m/s]); yaw,
  /// position and the biases take init_sigma's.
  double dynamic_min_sigma_rollpitch = 0.003;
  double dynamic_min_sigma_vel = 0.01;
  /// Self-monitoring (init_policy "dynamic" or "auto" only, where the alignment can restart
  /// the filter while moving): the filter declares itself lost when, over the last
  /// lost_after_s, the chi-square gates rejected at least lost_gated_share of the at least
  /// lost_min_tested features and landmarks they judged (fault-free: a few percent), when the
  /// speed exceeds lost_max_speed_m_s, or when it diverged; it then re-initializes (rest or
  /// alignment) and carries on from the lost pose's position and yaw.
  bool recover = true;
  double lost_after_s = 0.35;
  double lost_gated_share = 0.6;
  int lost_min_tested = 20;
  double lost_max_speed_m_s = 10.0;
  /// After static initialization (keys init_sigma_rollpitch, ..., init_sigma_ba): roll and
  /// pitch from the mean specific force, yaw and position 0 by convention, biases unknown.
  InitSigmas init_sigma{0.01, 1e-3, 1e-3, 0.02, 2e-3, 0.05};
  /// When the state is given from outside (`Msckf::initialize(x0)`; `vifault run --init truth`
  /// passes the ground truth, whose error is zero): keys given_init_sigma_rollpitch, ...
  /// Near zero; the static sigmas here made the filter spend its first seconds correcting
  /// errors that were not there (ATE and orientation NEES of truth starts in docs/vio.md).
  InitSigmas given_init_sigma{1e-4, 1e-4, 1e-4, 1e-4, 1e-5, 1e-4};

  // Guards.
  double max_position_sigma_m = 50.0;  ///< above this the filter reports divergence

  /// Fault monitors and mitigation (key `resilience`, vifault/vio/monitor.hpp).
  ResilienceConfig resilience;

  /// All problems, empty if valid.
  std::vector<std::string> validate() const;
};

/// What the initializers read (init.hpp, dynamic_init.hpp, initializer.hpp): the
/// initialization keys of MsckfConfig, documented there, and the filter values they depend on.
struct InitOptions {
  InitPolicy policy = InitPolicy::kStatic;
  double static_window_s = 0.0;            ///< [s]
  double static_rest_multiple = 0.0;       ///< of the noise model's std; infinite: no variance test
  double static_still_max_px = 0.0;        ///< [px]; 0: the still test is off
  int static_still_min_features = 0;
  double static_init_timeout_s = 0.0;      ///< [s]; 0: wait for rest
  double dynamic_window_s = 0.0;           ///< [s]
  int dynamic_min_features = 0;
  int dynamic_max_features = 0;
  double dynamic_outlier_px = 0.0;         ///< [px]
  double dynamic_max_residual_px = 0.0;    ///< [px]
  double dynamic_max_gravity_error = 0.0;  ///< fraction of g
  double dynamic_min_sigma_rollpitch = 0.0;  ///< [rad]
  double dynamic_min_sigma_vel = 0.0;      ///< [m/s]
  InitSigmas init_sigma{};
  double imu_noise_scale = 1.0;            ///< multiplies the sensor.yaml noise densities
  double imu_gap_max_s = 0.0;              ///< [s]
  double min_depth_m = 0.0;                ///< stereo depth accepted [m]
  double max_depth_m = 0.0;
};
InitOptions init_options(const MsckfConfig& c);

/// What the loss monitor reads (loss_monitor.hpp): MsckfConfig's recover and lost_* keys.
struct LossOptions {
  bool enabled = false;             ///< recover, and a policy that can restart while moving
  double after_s = 0.0;             ///< [s]
  double gated_share = 0.0;         ///< of the features and landmarks judged
  int min_tested = 0;
  double max_speed_m_s = 0.0;       ///< [m/s]
};
LossOptions loss_options(const MsckfConfig& c);

/// Parses `j` strictly (unknown keys throw), then validates; throws InputError naming
/// `source` and the key.
MsckfConfig parse_msckf_config(const Json& j, const std::string& source);
Json to_json(const MsckfConfig& c);

}  // namespace vifault::vio
