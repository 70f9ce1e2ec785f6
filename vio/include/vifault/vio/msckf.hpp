#pragma once
// The stereo MSCKF estimator: feed IMU samples with add_imu() and per-frame feature
// observations with process_frame(); every frame returns the state at the frame time, also
// when the frame is empty or rejected. No input can make it assert, abort or hang.
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <vector>

#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"
#include "vifault/vio/state.hpp"
#include "vifault/vio/updater.hpp"

namespace vifault::vio {

struct FrameResult {
  TimeNs t_ns = 0;
  bool initialized = false;
  ImuState state;               ///< at t_ns (or the current state if the frame was rejected)
  Vec15 P_diag = Vec15::Zero(); ///< IMU covariance diagonal
  Mat6 P_pose = Mat6::Zero();   ///< covariance of [dtheta dp]
  FrameHealth health;
  double update_ms = 0.0;       ///< wall time of the update (not part of any output bytes)
};

class Msckf {
 public:
  Msckf(const MsckfConfig& cfg, const CameraCalib& cam0, const CameraCalib& cam1,
        const ImuCalib& imu);

  /// Starts from a given state (e.g. truth passed by the app) with the config's
  /// `given_init_sigma`.
  void initialize(const ImuState& x0);
  /// Same with an explicit IMU covariance.
  void initialize(const ImuState& x0, const Mat15& P0);

  /// Buffers one IMU sample; non-finite, out-of-range or out-of-order samples are rejected
  /// (returns false, flagged in the next frame's health).
  bool add_imu(const ImuSample& s);

  /// Propagates to the frame time, augments a clone, updates the SLAM landmarks seen in the
  /// frame, updates with the tracks that ended or reached the end of the window (moving some
  /// of the latter into the state as landmarks), marginalizes the oldest clone.
  FrameResult process_frame(const FrameObservations& f);

  bool initialized() const { return initialized_; }
  const FilterState& state() const { return s_; }
  const MsckfConfig& config() const { return cfg_; }

 private:
  struct TrackObs {
    TimeNs t_ns;
    int cam;
    Vec2 uv;
    Vec2 m;
  };
  struct SlamObs {
    int cam;
    Vec2 uv;
  };
  struct PendingLandmark {
    std::uint64_t id;
    Vec3 p_W;                    ///< triangulated (before the update)
    std::vector<int> clone_ids;
    RangeRows top;
    Eigen::VectorXd dx_c = {};   ///< the update's correction of its clones
  };
  void propagate_to(TimeNs t_ns, FrameHealth& h);
  void augment_clone();
  void slam_update(const std::vector<std::vector<SlamObs>>& obs, FrameHealth& h);
  void update(const std::vector<std::uint64_t>& ids, TimeNs t_now, FrameHealth& h);
  bool add_landmark(const PendingLandmark& pl);  ///< false if refused (poor depth)
  void remove_landmark(int j);
  void marginalize_oldest();
  void prune_imu();
  void guard(FrameHealth& h, const FilterState& before);
  FrameResult make_result(const FrameHealth& h) const;

  MsckfConfig cfg_;
  Rig rig_;
  ImuCalib imu_calib_;
  ImuNoise noise_;
  FilterState s_;
  FilterState before_;   ///< state before the frame's updates (reverted to on failure)
  UpdateWorkspace ws_;
  bool initialized_ = false;
  std::deque<ImuSample> imu_;
  std::map<std::uint64_t, std::vector<TrackObs>> tracks_;
  TimeNs last_frame_t_ns_ = 0;
  bool have_frame_ = false;
  TimeNs first_frame_t_ns_ = 0;  ///< time of the first accepted frame (forced-init timeout)
  std::uint32_t pending_flags_ = 0;
};

}  // namespace vifault::vio
