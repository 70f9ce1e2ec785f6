#pragma once
// The stereo MSCKF estimator: feed IMU samples with add_imu() and per-frame feature
// observations with process_frame(); every frame returns the state at the frame time, also
// when the frame is empty or rejected. No input can make it assert, abort or hang.
//
// The frame-processing orchestration; the units it drives live in vio/src/msckf: the IMU
// propagator (propagator.hpp), the state operations (state_ops.hpp), the SLAM and MSCKF
// updaters (updater_slam.hpp, updater_msckf.hpp) and the track database.
#include <cstdint>
#include <deque>
#include <memory>

#include "vifault/core/camera.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

struct Rig;
class ImuPropagator;
class TrackDatabase;
class UpdaterMsckf;
class UpdaterSlam;
class FaultMonitor;
struct FrontendStats;
struct InitWindow;

struct FrameResult {
  TimeNs t_ns = 0;
  bool initialized = false;
  ImuState state;               ///< at the frame's IMU time t_ns + time_offset_s (or the
                                ///< current state if the frame was rejected)
  Vec15 P_diag = Vec15::Zero(); ///< navigation covariance diagonal
  Mat6 P_pose = Mat6::Zero();   ///< covariance of [dtheta dp]
  FrameHealth health;
  double update_ms = 0.0;       ///< wall time of the update (not part of any output bytes)
};

class Msckf {
 public:
  Msckf(const MsckfConfig& cfg, const CameraCalib& cam0, const CameraCalib& cam1,
        const ImuCalib& imu);
  ~Msckf();
  Msckf(Msckf&&) noexcept;
  Msckf& operator=(Msckf&&) noexcept;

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
  /// `images`: the frontend's image health of this frame (FrontendStats), which the camera
  /// fault monitors use when given.
  FrameResult process_frame(const FrameObservations& f, const FrontendStats* images = nullptr);

  bool initialized() const { return initialized_; }
  const FilterState& state() const { return s_; }
  const MsckfConfig& config() const { return cfg_; }

 private:
  /// The initialization policy (init.hpp, dynamic_init.hpp) at a frame; true once
  /// initialized.
  bool try_initialize(const FrameObservations& f, FrameHealth& h);
  /// The initializers of cfg.init_policy at this frame.
  bool try_initialize_now(const FrameObservations& f, FrameHealth& h);
  /// The visual-inertial alignment over the window ending at f (cfg.init_policy "dynamic" or
  /// "auto"); true if it initialized the filter.
  /// Adds the frame to the static window's tracks; whether they stand still (still_test).
  bool still_at_rest(const FrameObservations& f);
  bool try_dynamic_initialize(const FrameObservations& f, FrameHealth& h);
  /// With the frame's valid observations (false if there is none): a clone of the frame, the
  /// observations into the landmarks' and the tracks' lists, the landmarks not seen out of the
  /// state, the SLAM update, the MSCKF update of the tracks that ended or reach the oldest
  /// clone, and the marginalization of that clone.
  bool update_with_frame(const FrameObservations& f, FrameHealth& h);
  /// Reverts a frame that left something non-finite, conditions the covariance, flags
  /// divergence.
  void guard(FrameHealth& h);
  FrameResult make_result(const FrameHealth& h) const;
  /// After a frame's updates: whether the filter is lost (MsckfConfig::recover). Inconsistent
  /// (gates, speed, divergence): it flags the frame and starts re-initializing. Without vision
  /// (no features for lost_after_s): it flags the frame and dead-reckons on the IMU in
  /// mode kLost until the gates accept features again (kFlagRecovered).
  void check_lost(FrameHealth& h);

  MsckfConfig cfg_;
  ImuCalib imu_calib_;
  FilterState s_;
  FilterState before_;  ///< state before the frame's updates (reverted to on failure)
  std::unique_ptr<Rig> rig_;
  std::unique_ptr<ImuPropagator> propagator_;
  std::unique_ptr<TrackDatabase> tracks_;
  std::unique_ptr<UpdaterSlam> slam_updater_;
  std::unique_ptr<UpdaterMsckf> msckf_updater_;
  std::unique_ptr<FaultMonitor> monitor_;
  std::unique_ptr<InitWindow> init_window_;  ///< frames of the dynamic alignment
  bool initialized_ = false;
  TimeNs last_frame_t_ns_ = 0;
  bool have_frame_ = false;
  TimeNs first_frame_t_ns_ = 0;  ///< time of the first accepted frame (forced-init timeout)
  std::uint32_t pending_flags_ = 0;
  // Self-monitoring.
  struct GateCount {
    TimeNs t_ns;
    int gated, tested;
  };
  std::deque<GateCount> gates_;    ///< the gates' verdicts of the last lost_after_s
  TimeNs s_init_t_ns_ = 0;         ///< time of the last (re-)initialization
  bool estimate_td_ = false;       ///< the time offset is in the estimated state
  bool recovering_ = false;        ///< lost; the next initialization continues lost_state_
  bool blind_ = false;             ///< vision lost: dead reckoning until features are accepted
  bool vision_seen_ = false;       ///< a frame had features since the (re-)initialization
  TimeNs last_seen_t_ns_ = 0;      ///< the last frame with features
  ImuState lost_state_;
  Vec3 init_gap_W_ = Vec3::Zero();  ///< motion from the loss to the alignment's window start
};

}  // namespace vifault::vio
