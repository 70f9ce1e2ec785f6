#pragma once
// The MSCKF updater: the tracks that ended or reached the oldest clone are triangulated, their
// measurements projected on the left null space of the feature (the feature marginalized),
// gated and used together in one information-form update over the clones. A track still seen
// over the whole window takes a free landmark slot after the update (delayed initialization
// from its range rows).
#include <cstdint>
#include <vector>

#include "feature_model.hpp"
#include "state_ops.hpp"
#include "track_database.hpp"
#include "triangulation.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"

namespace vifault::vio {

class UpdaterMsckf {
 public:
  UpdaterMsckf(const MsckfConfig& cfg, const Rig& rig)
      : cfg_(cfg), rig_(rig), tri_(triangulation_options(cfg)) {}

  /// Updates with the tracks `ids` of `tracks` (the longest first, at most
  /// max_features_per_update); `t_now_ns` is the newest frame's time. Fills the update's
  /// counts and statistics in h.
  void update(FilterState& s, const TrackDatabase& tracks, const std::vector<std::uint64_t>& ids,
              TimeNs t_now_ns, FrameHealth& h);
  /// The pixel noise of the next updates [px] (mitigation; the config's sigma_px otherwise).
  void set_pixel_sigma(double sigma_px) { cfg_.sigma_px = sigma_px; }

  /// The last update's evidence on the time offset along the clones' td directions: the score
  /// g = u^T H^T S^-1 r and its information u^T H^T S^-1 H u, a gyro bias error's directions
  /// eliminated (0 without an update). A consistent filter's g is zero-mean with variance
  /// `information`, independent over frames.
  struct OffsetScore {
    double g = 0.0, information = 0.0;
  };
  const OffsetScore& offset_score() const { return score_; }

 private:
  struct PendingLandmark {
    std::uint64_t id;
    Vec3 p_W;  ///< triangulated (before the update)
    std::vector<int> clone_ids;
    RangeRows top;
    Eigen::VectorXd dx_c = {};  ///< the update's correction of its clones
  };
  /// A track's contribution once it passed the gates.
  struct UsedTrack {
    std::vector<int> clone_ids;
    Eigen::MatrixXd J_f;  ///< information of the projected rows, compact over clone_ids
    Eigen::VectorXd b_f;
    Vec3 p_W = Vec3::Zero();  ///< triangulated
    int n_clones = 0, n_obs = 0, dof = 0;
    double r2 = 0.0, chi2 = 0.0;
  };
  /// The ids, the longest tracks first, at most `cap`.
  static std::vector<std::uint64_t> longest_first(const TrackDatabase& tracks,
                                                  const std::vector<std::uint64_t>& ids, int cap);
  /// The track's observations in the clones, triangulated, linearized (into H_x_, H_f_, r_),
  /// through the reprojection and chi-square gates and projected. False (counted in h) where
  /// it fails one.
  bool use_track(const FilterState& s, const std::vector<TrackObs>& track, double sigma2,
                 UsedTrack& u, FrameHealth& h);
  /// J = sum H^T H / sigma2, b = sum H^T r / sigma2 over the clone columns.
  static void information(const FilterState& s, const std::vector<UsedTrack>& used,
                          double sigma2, Eigen::MatrixXd& J, Eigen::VectorXd& b);
  /// The score of the update just made (its workspace and information J over the clones).
  void compute_offset_score(const FilterState& s, const Eigen::MatrixXd& J);
  /// Moves a feature into the state; false if refused (poor depth).
  bool add_landmark(FilterState& s, const PendingLandmark& pl) const;

  MsckfConfig cfg_;
  Rig rig_;
  TriangulationOptions tri_;
  UpdateWorkspace ws_;
  OffsetScore score_;
  std::vector<WindowObservation> obs_;  ///< the current track's, in the clones
  Eigen::MatrixXd H_x_, H_f_;           ///< the current track's linearization
  Eigen::VectorXd r_;
};

}  // namespace vifault::vio
