#pragma once
// Fault plans: a list of faults (type, window, severity, streams, seed) read from JSON with the
// strict JsonReader. parse_fault_plan() checks everything that does not depend on the sequence;
// resolve_windows() (called by FaultInjector) checks the windows against the sequence.
// docs/faults.md describes every type and key.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault::faults {

enum class FaultType {
  // Camera faults (paper)
  kCameraDrop,
  kCameraRandomDrop,
  kCameraNoise,
  // Camera faults (beyond the paper)
  kCameraOcclusion,
  kCameraExposure,
  kCameraBlur,
  kCameraFreeze,
  kCameraDesync,
  kCameraTimeOffset,
  kCameraJitter,
  // IMU faults (paper)
  kImuNoise,
  kImuScale,
  kImuDropout,
  kImuBiasDrift,
  // IMU faults (beyond the paper)
  kImuSaturation,
  kImuSpike,
  kImuFreeze,
  kImuBiasStep,
  kImuTimeOffset,
  kImuJitter,
};

/// "camera_drop", ...; fault_type_from_string() throws InputError listing the valid names.
std::string to_string(FaultType t);
FaultType fault_type_from_string(const std::string& s, const std::string& where);
std::vector<std::string> all_fault_type_names();
bool is_camera_fault(FaultType t);
/// Faults that change pixels (skipped, but still logged, for sequences without images).
bool is_pixel_fault(FaultType t);

/// Where a fault window starts: a camera frame index, an IMU sample index, or a time from the
/// sequence start (the earlier of the first camera frame and the first IMU sample).
struct FaultStart {
  enum class Kind { kFrame, kSample, kTime } kind = Kind::kTime;
  long long index = 0;  ///< for kFrame / kSample
  double time_s = 0.0;  ///< for kTime [s]
};

/// How long a fault lasts: a count of frames or samples, a time, or to the end of the sequence.
struct FaultDuration {
  enum class Kind { kFrames, kSamples, kTime, kEnd } kind = Kind::kEnd;
  long long count = 0;  ///< for kFrames / kSamples
  double time_s = 0.0;  ///< for kTime [s]
};

/// One fault. Only the severity keys of its type may appear in the JSON; the others keep their
/// defaults and are ignored.
struct FaultSpec {
  std::string id;
  FaultType type = FaultType::kCameraDrop;
  FaultStart start;
  FaultDuration duration;
  bool cam0 = true;  ///< camera faults: acts on the left camera
  bool cam1 = true;  ///< camera faults: acts on the right camera
  bool gyro = true;  ///< IMU faults with `sensors`: acts on the gyroscope
  bool accel = true; ///< IMU faults with `sensors`: acts on the accelerometer
  std::uint64_t seed = 0;  ///< mixed with the plan seed for this fault's random stream

  double probability = 0.0;  ///< camera_random_drop, imu_spike: per frame / sample [0, 1]
  bool independent = false;  ///< camera_random_drop: draw each camera separately
  double sigma = 0.0;        ///< camera_noise: additive Gaussian std [grey levels]
  double factor = 1.0;       ///< imu_noise: total std / nominal std (>= 1); imu_scale: gain
  // camera_occlusion
  double fraction = 0.1;     ///< image area covered (0, 1]
  int blobs = 1;             ///< number of discs sharing the area
  std::string mode = "opaque";  ///< "opaque" or "blur"
  double value = 0.0;        ///< opaque grey level [0, 255]
  double blur_sigma_px = 8.0;   ///< blur mode Gaussian std [px]
  bool per_frame = false;    ///< new blob positions every frame (else fixed for the window)
  // camera_exposure: out = gain * in + offset, saturated to 0..255
  double gain = 1.0;
  double offset = 0.0;       ///< [grey levels]
  // camera_blur
  std::string kernel = "motion";  ///< "motion" or "defocus"
  double length_px = 9.0;    ///< motion blur length [px]
  double angle_deg = 0.0;    ///< motion direction, 0 = along +u [deg]
  double radius_px = 3.0;    ///< defocus disc radius [px]
  // camera_desync
  int lag_frames = 1;        ///< the camera delivers the image of lag_frames earlier
  // time faults
  double offset_s = 0.0;     ///< camera/imu_time_offset: added to the time stamps [s]
  double sigma_s = 0.0;      ///< camera/imu_jitter: time stamp noise std [s]
  // IMU bias / saturation / spikes (per axis, body frame)
  Vec3 gyro_rate = Vec3::Zero();     ///< imu_bias_drift [rad/s^2]
  Vec3 accel_rate = Vec3::Zero();    ///< imu_bias_drift [m/s^3]
  Vec3 gyro_offset = Vec3::Zero();   ///< imu_bias_step [rad/s]
  Vec3 accel_offset = Vec3::Zero();  ///< imu_bias_step [m/s^2]
  double gyro_limit = 0.0;   ///< imu_saturation: |omega| clipped per axis [rad/s]; 0 = off
  double accel_limit = 0.0;  ///< imu_saturation: |a| clipped per axis [m/s^2]; 0 = off
  double gyro_magnitude = 0.0;   ///< imu_spike: outlier size [rad/s]
  double accel_magnitude = 0.0;  ///< imu_spike: outlier size [m/s^2]
};

struct FaultPlan {
  std::uint64_t seed = 0;
  std::vector<FaultSpec> faults;  ///< applied in this order
};

/// Parses a plan; throws one InputError listing every problem ("<source>: fault 'id': key
/// 'k': ..."). Windows are checked later against the sequence (resolve_windows).
FaultPlan parse_fault_plan(const Json& j, const std::string& source);
FaultPlan load_fault_plan(const std::filesystem::path& file);
/// The effective plan (every key of every fault, defaults filled in), parseable again.
Json to_json(const FaultPlan& plan);

/// A fault window resolved on the nominal streams: camera faults cover frames [first, last),
/// IMU faults cover samples [first, last); t_start_ns is the time the fault starts (used by
/// ramps), t_end_ns the time just after its window.
struct ResolvedWindow {
  std::int64_t first = 0;
  std::int64_t last = 0;
  TimeNs t_start_ns = 0;
  TimeNs t_end_ns = 0;
  bool contains(std::int64_t i) const { return i >= first && i < last; }
};

/// Resolves every fault's window on the nominal camera and IMU time lists; throws one
/// InputError naming the fault id and key of every window outside the sequence.
std::vector<ResolvedWindow> resolve_windows(const FaultPlan& plan,
                                            const std::vector<TimeNs>& cam_t_ns,
                                            const std::vector<TimeNs>& imu_t_ns,
                                            const std::string& source = "fault plan");

}  // namespace vifault::faults
