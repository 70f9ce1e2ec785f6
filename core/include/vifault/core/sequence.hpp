#pragma once
// A visual-inertial sequence in EuRoC ASL layout, read and written without the images
// themselves (images are read lazily with load_image(), written by the renderer).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/imu.hpp"

namespace vifault {

struct CameraStream {
  CameraCalib calib;
  std::vector<TimeNs> t_ns;            ///< nominal camera timestamps, increasing
  std::vector<std::string> filenames;  ///< "<t_ns>.png", one per timestamp
};

struct Sequence {
  std::filesystem::path root;  ///< folder holding mav0/ (empty for in-memory sequences)
  CameraStream cam0;
  CameraStream cam1;
  ImuCalib imu_calib;
  std::vector<ImuSample> imu;
  std::vector<GroundTruthState> groundtruth;  ///< empty when the sequence has none
  bool has_images = true;  ///< false for sequences simulated with --no-images (vifault.json)

  /// Path of camera `cam`'s image `i` on disk.
  std::filesystem::path image_path(int cam, std::size_t i) const;
  /// Loads camera `cam`'s image `i` as 8-bit grey; throws InputError naming the file if it is
  /// missing, unreadable or not 8-bit single channel.
  cv::Mat load_image(int cam, std::size_t i) const;
};

/// Reads a EuRoC ASL folder (the folder that holds mav0/, or mav0/ itself). Accepts EuRoC's own
/// headers and ours; a malformed row is reported as file:line. Reads vifault.json if present.
Sequence read_euroc(const std::filesystem::path& dir);

/// Writes the CSVs and sensor.yaml files of a sequence into `dir` (which must exist), with
/// EuRoC's exact header lines. Does not write images.
void write_euroc_metadata(const std::filesystem::path& dir, const Sequence& seq);

/// Individual writers and readers, also used by faults/ and app/.
void write_imu_csv(const std::filesystem::path& file, const std::vector<ImuSample>& imu);
std::vector<ImuSample> read_imu_csv(const std::filesystem::path& file);
void write_camera_csv(const std::filesystem::path& file, const CameraStream& cam);
void write_groundtruth_csv(const std::filesystem::path& file,
                           const std::vector<GroundTruthState>& gt);
std::vector<GroundTruthState> read_groundtruth_csv(const std::filesystem::path& file);
std::string camera_sensor_yaml(const CameraCalib& c);
std::string imu_sensor_yaml(const ImuCalib& c);
CameraCalib read_camera_sensor_yaml(const std::filesystem::path& file);
ImuCalib read_imu_sensor_yaml(const std::filesystem::path& file);

/// A timed pose (trajectory sample).
struct StampedPose {
  TimeNs t_ns = 0;
  Pose T;
};

/// TUM trajectory files: "t_s tx ty tz qx qy qz qw", '#' comments. Timestamps are written with
/// nanosecond precision.
std::vector<StampedPose> read_tum(const std::filesystem::path& file);
void write_tum(const std::filesystem::path& file, const std::vector<StampedPose>& poses);

/// Reads a trajectory from a TUM file or a EuRoC ground-truth CSV (detected from content).
std::vector<StampedPose> read_trajectory(const std::filesystem::path& file);

}  // namespace vifault
