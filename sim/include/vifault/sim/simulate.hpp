#pragma once
// Sequence simulation: config, in-memory simulation (IMU, camera times, ground truth) and the
// EuRoC ASL writer with vifault.json and an optional image source (the renderer).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/config.hpp"
#include "vifault/core/rig.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/generators.hpp"
#include "vifault/sim/imu_synth.hpp"

namespace vifault::sim {

/// Version of the simulator's output (bump when the same config gives different bytes).
inline constexpr const char* kSimGeneratorVersion = "vifault-sim 2";  // 2: smoothing fit of trajectory files
/// EuRoC-like start time of simulated sequences (V1_01_easy starts at 1403715273.26 s).
inline constexpr TimeNs kDefaultStartTimeNs = 1403715273000000000LL;

/// The range of a simulated duration [s] (config key duration_s, simulate --duration).
inline constexpr double kMinDurationS = 1e-3;
inline constexpr double kMaxDurationS = 7.0 * 86400.0;
/// The most IMU samples (duration_s * imu.rate_hz) a simulation holds in memory: 2^27.
inline constexpr double kMaxImuSamples = 134217728.0;

/// Which trajectory to follow. The trajectory has its own seed: changing the master seed
/// changes only the sensor noise (and true biases), never the motion.
struct TrajectoryConfig {
  std::string type = "xr_walk";  ///< xr_walk | file | circle | static
  std::string file;              ///< TUM file or EuRoC ground-truth CSV (type "file")
  SplineFitOptions fit;          ///< how the file's poses are fitted (type "file")
  std::uint64_t seed = 7;        ///< trajectory seed (xr_walk), stream "trajectory.xr_walk"
  /// The sequence starts this far into the trajectory [s]: > 0 starts it in motion (e.g. an
  /// xr_walk mid-walk, a headset switched on while worn).
  double start_s = 0.0;
  XrWalkParams xr_walk;          ///< box, rest, speeds, look-around (duration/seed set from here)
  CircleParams circle;
  Vec3 static_position_m = Vec3(0.0, 0.0, 1.6);
  double static_yaw_deg = 0.0;
};

struct SimulateConfig {
  double duration_s = 60.0;                 ///< simulated time [s]
  std::uint64_t seed = 42;                  ///< master seed of the sensor noise
  TimeNs start_time_ns = kDefaultStartTimeNs;  ///< time of the first IMU sample [ns]
  TrajectoryConfig trajectory;
  ImuModel imu;
  /// At most the IMU rate. When it divides the IMU rate the camera times are IMU times; when
  /// not (30 Hz with 1 kHz), they fall between samples and the ground truth gets a row at each.
  double camera_rate_hz = 20.0;
  /// Kalibr rig folder (key "rig"; empty: EuRoC's VI-Sensor). parse_simulate_config reads it
  /// into rig_calib and takes the IMU's rate and noise from it.
  std::string rig;
  std::optional<Rig> rig_calib;
  Json render = Json::object();  ///< passed through to the renderer untouched

  /// Every problem of the values (cross-field checks included), empty if valid.
  std::vector<std::string> validate() const;
};

/// Strict parse: unknown keys, wrong types and bad values throw InputError naming `source`
/// and the key; then validates (InputError listing every problem). Relative trajectory files
/// are resolved against `base_dir` when given.
SimulateConfig parse_simulate_config(const Json& j, const std::string& source,
                                     const std::filesystem::path& base_dir = {});
/// parse_simulate_config of a file, relative trajectory files resolved against its folder.
SimulateConfig load_simulate_config(const std::filesystem::path& file);
/// The effective config (every key, defaults included); parse_simulate_config round-trips it.
Json to_json(const SimulateConfig& c);
/// Throws the InputError of parse_simulate_config (prefixed with `source`) for a config built
/// in code that validate() finds problems with.
void require_valid(const SimulateConfig& c, const std::string& source = "config");

/// The trajectory of a config (duration from cfg.duration_s). InputError for a missing or
/// malformed trajectory file, or one shorter than duration_s.
std::unique_ptr<Trajectory> make_trajectory(const SimulateConfig& cfg);

/// Number of IMU samples covering [0, duration_s] and the camera decimation (IMU samples per
/// camera frame).
std::size_t imu_sample_count(const SimulateConfig& cfg);
std::size_t camera_decimation(const SimulateConfig& cfg);
/// Whether every camera time is an IMU sample time (the camera rate divides the IMU rate,
/// and the periods in ns agree exactly).
bool camera_on_imu_times(const SimulateConfig& cfg);
/// The camera times from t_first to t_last: every camera_decimation()-th IMU time when
/// camera_on_imu_times(), else t_first + round(k * 1e9 / camera.rate_hz) ns.
std::vector<TimeNs> camera_times(const SimulateConfig& cfg, TimeNs t_first, TimeNs t_last);

/// Simulates IMU, camera timestamps (EuRoC rig calibration) and ground truth in memory.
/// has_images is false: images come from an ImageSource at write time.
Sequence simulate_sequence(const SimulateConfig& cfg);
Sequence simulate_sequence(const SimulateConfig& cfg, const Trajectory& traj);

/// One stereo frame from an image source: images CV_8UC1 at the cameras' resolution; depth
/// maps optional (empty, or CV_16UC1 millimetres along the optical axis, 0 = no surface; both or
/// neither, on every frame or none).
struct StereoFrame {
  cv::Mat left, right;
  cv::Mat depth0, depth1;
};

/// Renders the stereo pair of camera frame `frame_index` at body pose T_W_B. Throwing aborts
/// the write.
using ImageCallback =
    std::function<void(std::size_t frame_index, TimeNs t_ns, const Pose& T_W_B, StereoFrame& out)>;

struct WriteOptions {
  ImageCallback images;  ///< empty: no images, vifault.json says "has_images": false
  std::function<void(std::size_t done, std::size_t total)> progress;  ///< per camera frame
  std::string app_version;  ///< written to vifault.json when non-empty
};

/// Writes `seq` as a EuRoC ASL folder into `dir` (which must exist; use AtomicOutputDir):
/// mav0/... via write_euroc_metadata, PNGs into mav0/camN/data/<t_ns>.png when an image
/// callback is given (16-bit depth PNGs into mav0/depthN/data/ with a data.csv when it gives
/// depth maps; encoding runs on a writer thread while the next frame renders), and vifault.json (generator, version, seeds, effective config,
/// has_images, FNV-1a 64 content hash over the CSV/YAML files in sorted path order; for a
/// trajectory file, the fit's knots and residual as "trajectory_fit").
void write_sequence(const std::filesystem::path& dir, const Sequence& seq,
                    const SimulateConfig& cfg, const WriteOptions& opt = {});

/// FNV-1a 64 over "<relative path>\n<bytes>" of every .csv/.yaml file under dir, sorted by
/// path; returned as 16 hex digits.
std::string content_hash(const std::filesystem::path& dir);

}  // namespace vifault::sim
