#pragma once
// The SLAM updater: every landmark seen in the newest frame is measured against the newest
// clone (Jacobians at the first estimates), gated on the 9 states involved, and all that pass
// update the filter in one information-form update over [used landmarks, newest clone].
// Landmarks that failed the gate too many frames in a row leave the state.
#include <vector>

#include "feature_model.hpp"
#include "state_ops.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"

namespace vifault::vio {

/// An observation of a landmark in the newest frame.
struct SlamObs {
  int cam;
  Vec2 uv;  ///< distorted pixel [px]
};

class UpdaterSlam {
 public:
  UpdaterSlam(const MsckfConfig& cfg, const Rig& rig) : cfg_(cfg), rig_(rig) {}

  /// `obs[j]`: the observations of landmark j in the newest frame (one per camera, in camera
  /// order). Counts in h.n_slam_used and h.n_slam_gated.
  void update(FilterState& s, const std::vector<std::vector<SlamObs>>& obs, FrameHealth& h);
  /// The pixel noise of the next updates [px] (mitigation; the config's sigma_px otherwise).
  void set_pixel_sigma(double sigma_px) { cfg_.sigma_px = sigma_px; }

 private:
  MsckfConfig cfg_;
  Rig rig_;
  UpdateWorkspace ws_;
};

}  // namespace vifault::vio
