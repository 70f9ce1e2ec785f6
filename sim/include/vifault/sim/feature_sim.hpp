#pragma once
// Feature-track simulator: landmarks on the walls, floor and ceiling of a room box around the
// trajectory, projected into the stereo rig at the camera times with pixel noise, with track
// births, losses and stereo misses like a real tracker. Output is the per-frame structure the
// image frontend produces (FrameObservations), so the backend cannot tell them apart.
#include <cstdint>
#include <string>
#include <vector>

#include "vifault/core/camera.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"

namespace vifault::sim {

struct FeatureSimConfig {
  double sigma_px = 1.0;            ///< pixel noise per coordinate [px]
  int target_tracks = 200;          ///< tracks kept alive per frame (new ones born to refill)
  double room_x_m = 10.0;           ///< minimum room size; grown to hold the trajectory [m]
  double room_y_m = 12.0;
  double room_z_m = 4.0;
  double wall_margin_m = 1.5;       ///< minimum distance of the walls from the trajectory [m]
  double landmark_density_per_m2 = 15.0;
  double track_loss_prob = 0.03;    ///< per-frame probability a visible track is lost
  double stereo_miss_prob = 0.05;   ///< per-frame probability the right view is missing
  double max_range_m = 20.0;
  double min_range_m = 0.3;
  double border_px = 4.0;           ///< features are only tracked this far inside the image
  int grid_cols = 8;                ///< detection buckets (spread of new features)
  int grid_rows = 5;

  std::vector<std::string> validate() const;
};

FeatureSimConfig parse_feature_sim_config(const Json& j, const std::string& source);
Json to_json(const FeatureSimConfig& c);

struct FeatureSimOutput {
  std::vector<FrameObservations> frames;  ///< one per camera time, in order
  std::vector<Vec3> landmarks_W;          ///< all landmarks [m]
};

/// Body pose at t_ns from ground-truth rows sorted by time: the exact row if present, else
/// geodesic interpolation; false outside the rows' time range.
bool pose_at(const std::vector<GroundTruthState>& gt, TimeNs t_ns, Pose& T_W_B);

/// Simulates the feature tracks at `cam_t_ns` along the ground truth `gt` (e.g. the sequence's
/// 200 Hz rows, which contain the camera times exactly). Deterministic in `seed` (streams
/// "features.landmarks", "features.tracks", "features.noise"). An invalid `cfg` is an
/// InputError listing its problems.
FeatureSimOutput simulate_features(const std::vector<GroundTruthState>& gt,
                                   const std::vector<TimeNs>& cam_t_ns, const CameraCalib& cam0,
                                   const CameraCalib& cam1, const FeatureSimConfig& cfg,
                                   std::uint64_t seed);

}  // namespace vifault::sim
