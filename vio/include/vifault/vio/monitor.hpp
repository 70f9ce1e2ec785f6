#pragma once
// Online fault monitors and their mitigation (docs/vio.md, "Fault monitors").
//
// The monitors see only what a device has: the IMU samples, the frames' feature observations
// and the filter's own corrections; never the ground truth nor the fault log. Per frame and per
// stream (cam0, cam1, gyro, accel) they give a fault probability in [0, 1] and a suspected
// fault kind, written into FrameHealth (health.csv) and, as detection intervals, into
// detections.csv. With `mitigation` on, the filter acts on them gradually: implausible,
// frozen, clipped and spiking IMU samples are left out (the propagator bridges the gap with its
// constant-velocity fallback), the IMU noise is inflated by the measured noise ratio, the bias
// covariance is inflated while the vision corrections show the bias moving (once by a step's
// size when the samples show a step), a rest window whose gyro ramps linearly starts the
// filter with that drift known, and the camera-IMU time offset is estimated once the updates'
// score test along it sees one.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/time.hpp"

namespace vifault::vio {

struct ResilienceConfig {
  /// Act on the detections (see the header comment). The monitors run either way.
  bool mitigation = false;
  /// With mitigation: once the time-offset evidence below reaches its alarm, the filter
  /// estimates the camera-IMU time offset (as MsckfConfig's estimate_time_offset does from the
  /// start), so a late or early camera is followed instead of read as a moving bias. An
  /// estimate off its configured value by time_offset_alarm_s (and by three sigma) is a camera
  /// time offset (p = 0.5 there, from 0 at half of it).
  bool estimate_time_offset = true;
  double time_offset_alarm_s = 0.003;  ///< [s]
  /// Time-offset evidence before the filter estimates the offset: the score test of the MSCKF
  /// updates along the clones' offset directions (a gyro bias error's eliminated), the scores
  /// and their information summed over time_offset_window_s (exponentially forgotten); a sum
  /// at time_offset_alarm_z times the square root of its information is a camera time offset
  /// (p = 0.5; from 0 at half of it), and with mitigation the filter estimates the offset from
  /// then on. Judged only time_offset_hold_s after any other verdict (an IMU or camera fault's
  /// errors are not an offset's).
  double time_offset_window_s = 5.0;
  double time_offset_alarm_z = 6.0;
  double time_offset_hold_s = 1.0;
  // IMU plausibility (per sample). Head motion: specific force within g +- this.
  double max_dynamic_accel = 6.0;  ///< | |a| - g | above is implausible [m/s^2]
  double max_gyro_rate = 10.0;     ///< |omega| above is implausible [rad/s]
  double spike_gyro = 0.4;         ///< jump from the last accepted sample [rad/s]
  double spike_accel = 4.0;        ///< jump from the last accepted sample [m/s^2]
  /// A value repeated exactly on an axis at or above these magnitudes counts as clipped.
  double clip_min_gyro = 0.5;    ///< [rad/s]
  double clip_min_accel = 5.0;   ///< [m/s^2]
  /// Noise level: rms of the second difference over this window against the noise model.
  double noise_window_s = 0.25;
  double noise_alarm_ratio = 2.0;  ///< measured / model std at which p = 0.5
  /// Time stamps: a spacing beyond gap_periods nominal periods is a dropout; one off the
  /// nominal period by more than timestamp_tolerance (fraction) is irregular, and a frame
  /// interval with more than jitter_alarm_fraction irregular spacings is jitter.
  double gap_periods = 2.5;
  double timestamp_tolerance = 0.2;
  double jitter_alarm_fraction = 0.1;
  /// Camera time stamps: a frame spacing off the median spacing of the last frames by more than
  /// this [s] is irregular; more than jitter_alarm_fraction of the last 20 is camera jitter.
  double frame_time_tolerance_s = 0.001;
  /// Bias monitor: the updates' orientation (velocity) corrections summed over bias_window_s
  /// against what the filter expects of them: z = |sum of corrections|^2 / sum of the
  /// covariance traces they removed (about 1 for a consistent filter, whose corrections are
  /// white); p = 0.5 at z = bias_alarm_z, and only if the mean correction rate is at least
  /// gyro_bias_floor / accel_bias_floor (the estimate of the bias error left after propagation).
  double bias_window_s = 1.0;
  /// Seconds after initialization before the bias monitor judges.
  double bias_warmup_s = 1.0;
  double bias_alarm_z = 40.0;
  double gyro_bias_floor = 0.002;   ///< [rad/s]
  double accel_bias_floor = 0.05;   ///< [m/s^2]
  /// Consistency: the share of the features the chi-square gates rejected over the last
  /// gate_window frames (at least 10 features judged); p = 0.5 at gate_alarm_fraction. A
  /// propagation that vision keeps rejecting, with nothing in the samples to explain it, is
  /// named a gyro bias drift. Mitigation: orientation and gyro-bias variance +=
  /// (gate_inflation_sigma)^2 per frame while detected and no camera is suspect, so the updates
  /// are accepted again.
  int gate_window = 10;
  double gate_alarm_fraction = 0.5;
  double gate_inflation_sigma = 0.005;  ///< [rad], [rad/s]
  /// Step: per axis, a quadratic trend plus a step fitted to the accepted samples of
  /// 2 x step_half_window_s; a step at step_alarm_z times its noise std (white noise of the
  /// model) marks the sensor, and a bias alarm within step_memory_s after it is named a bias
  /// step rather than a drift.
  double step_half_window_s = 0.05;
  double step_alarm_z = 8.0;
  double step_memory_s = 3.0;
  /// Mitigation: bias random walk added per frame = (gain x estimated bias rate error)^2 dt.
  double bias_inflation_gain = 3.0;
  /// Camera: a frame with fewer observations of a camera than this fraction of the running
  /// median is suspect (blackout, occlusion); none at all is a drop.
  double min_obs_fraction = 0.3;
  /// Image frontend: more than this share of the stereo matches rejected is a desync (cam1).
  double desync_rejected_fraction = 0.3;
  /// Image frontend: an estimated pixel noise std at this level is noise (p = 0.5; p rises from
  /// 0 at half of it) [grey levels]; a sharpness below blur_alarm_ratio of its running level is
  /// blur (p = 0.5 there, 1 at half the ratio's distance again).
  double image_noise_alarm_dn = 5.0;
  double blur_alarm_ratio = 0.7;
  /// Image frontend: this share of smooth cells (FrontendStats::smooth_cells) is an occlusion
  /// (p = 0.5).
  double smooth_cells_alarm = 0.015;
  /// A camera whose tracks did not move (median displacement below this) while the gyro turned
  /// the view by more than freeze_min_motion_px is frozen.
  double freeze_max_motion_px = 0.05;
  double freeze_min_motion_px = 2.0;
  /// Probability kept from the previous frame (per frame); an interval closes below 0.5.
  double decay = 0.5;

  std::vector<std::string> validate() const;
};
ResilienceConfig parse_resilience_config(const Json& j, const std::string& source);
Json to_json(const ResilienceConfig& c);

/// The monitored streams, in the order of FrameHealth::p_fault.
enum class Stream : std::uint8_t { kCam0 = 0, kCam1 = 1, kGyro = 2, kAccel = 3 };
inline constexpr int kNumStreams = 4;
const char* stream_name(int stream);

/// Suspected kinds, named as the fault types they point at (docs/faults.md).
enum class FaultKind : std::uint8_t {
  kNone = 0,
  kUnknown,
  kImuDropout,
  kImuJitter,
  kImuFreeze,
  kImuSaturation,
  kImuScale,
  kImuSpike,
  kImuNoise,
  kImuBiasDrift,
  kCameraDrop,
  kCameraFreeze,
  kCameraOcclusion,
  kCameraNoise,
  kCameraRandomDrop,
  kCameraExposure,
  kCameraDesync,
  kCameraJitter,
  kCameraBlur,
  kCameraTimeOffset,
  kImuBiasStep,
};
const char* fault_kind_name(FaultKind k);
/// The kind fault_kind_name() calls `name`; kUnknown where none does.
FaultKind fault_kind_from_name(std::string_view name);
/// The one past the last kind (for iterating over them).
inline constexpr int kFaultKindCount = static_cast<int>(FaultKind::kImuBiasStep) + 1;

/// Fault types of the faults registry that no FaultKind names, each with the kind the monitors
/// raise for it instead. An IMU time offset moves the IMU against the cameras exactly as the
/// cameras' own offset does: which clock is off cannot be told, and the monitors name it
/// camera_time_offset, on the cameras. Every other fault type has its FaultKind (a test holds
/// the two lists against the registry, so a new fault type is named or listed here).
struct UnnamedFaultType {
  const char* type;
  FaultKind seen_as;
};
inline constexpr UnnamedFaultType kUnnamedFaultTypes[] = {
    {"imu_time_offset", FaultKind::kCameraTimeOffset}};

/// One stream's verdict at a frame.
struct StreamVerdict {
  double p = 0.0;
  FaultKind kind = FaultKind::kNone;
};
/// A verdict at or above this p is a detection (an interval of detections.csv is open; the
/// mitigations that wait for a detection act).
constexpr double kDetectedP = 0.5;
inline bool detected(const StreamVerdict& v) { return v.p >= kDetectedP; }
using Verdicts = std::array<StreamVerdict, kNumStreams>;

/// detections.csv from the per-frame verdicts (times t_ns, one per processed frame):
/// `t_ns,stream,event,kind,confidence`; a `start` and an `end` row (stream `all`) at the first
/// and last frame, an `onset` where a stream's p reaches 0.5 (the interval's dominant kind,
/// whose verdicts sum to the most p over its frames, and p at onset), an `offset` where it falls
/// below (the same kind, p then); intervals still open close at the end time.
std::string detections_csv(const std::vector<TimeNs>& t_ns, const std::vector<Verdicts>& v);

}  // namespace vifault::vio
