#pragma once
// Plain measurement structs passed between stages (no logic).
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/imu.hpp"

namespace vifault {

/// A stereo pair at one camera timestamp. An empty cv::Mat means that camera's frame is
/// missing (dropped). Images are CV_8UC1.
struct StereoFrame {
  TimeNs t_ns = 0;
  std::int64_t index = 0;  ///< index in the sequence's nominal camera time list
  cv::Mat left;
  cv::Mat right;
};

/// One observation of a feature track in one camera, in distorted pixel coordinates.
struct FeatureObservation {
  std::uint64_t id = 0;  ///< track id, stable along the track
  int cam = 0;           ///< 0 left, 1 right
  Vec2 uv = Vec2::Zero();
};

/// All feature observations at one camera time, as the frontend (or the simulated-track
/// generator) hands them to the backend.
struct FrameObservations {
  TimeNs t_ns = 0;
  std::int64_t index = 0;
  bool has_left = true;   ///< false when the left frame was missing
  bool has_right = true;  ///< false when the right frame was missing
  std::vector<FeatureObservation> obs;
};

}  // namespace vifault
