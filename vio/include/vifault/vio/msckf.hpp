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
class Initializer;
class LossMonitor;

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
  /// An invalid `cfg` is an InputError listing its problems (MsckfConfig::validate()).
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
  /// The initializer (initializer.hpp) at a frame; true once initialized. After a loss the
  /// new state carries on from the lost pose.
  bool try_initialize(const FrameObservations& f, FrameHealth& h);
  /// With the frame's valid observations (false if there is none): a clone of the frame, the
  /// observations into the landmarks' and the tracks' lists, the landmarks not seen out of the
  /// state, the SLAM update, the MSCKF update of the tracks that ended or reach the oldest
  /// clone, and the marginalization of that clone.
  bool update_with_frame(const FrameObservations& f, FrameHealth& h);
  /// Reverts a frame that left something non-finite, conditions the covariance, flags
  /// divergence.
  void guard(FrameHealth& h);
  FrameResult make_result(const FrameHealth& h) const;
  /// Mitigation: the updates' pixel noise for this frame, the configured one grown by the
  /// image motion over the cameras' stamp jitter while camera_jitter is detected
  /// (`rotation_rad` turned over the frame's `dt_s`).
  void set_pixel_sigma(double rotation_rad, double dt_s);
  /// After a frame's updates, the loss monitor (loss_monitor.hpp); an inconsistent filter
  /// drops its state and starts re-initializing (MsckfConfig::recover).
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
  std::unique_ptr<Initializer> initializer_;
  std::unique_ptr<LossMonitor> loss_;
  bool initialized_ = false;
  TimeNs last_frame_t_ns_ = 0;
  bool have_frame_ = false;
  TimeNs first_frame_t_ns_ = 0;  ///< time of the first accepted frame (forced-init timeout)
  std::uint32_t pending_flags_ = 0;
  bool estimate_td_ = false;       ///< the time offset is in the estimated state
  bool recovering_ = false;        ///< lost; the next initialization continues lost_state_
  ImuState lost_state_;
};

}  // namespace vifault::vio
