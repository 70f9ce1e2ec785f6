#pragma once
// The filter's initialization policy as one unit (in the spirit of OpenVINS's
// InertialInitializer): at each frame before the filter runs, the initializers of
// InitOptions::policy in turn (rest from the IMU, rest seen by the cameras, the
// visual-inertial alignment) and the windows they keep between frames.
#include <cstdint>
#include <deque>
#include <optional>

#include "dynamic_init.hpp"
#include "init.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

struct Rig;

/// A start the initializer found.
struct InitStart {
  ImuState x;
  Mat15 P = Mat15::Zero();
  std::uint32_t flags = 0;   ///< kFlagForcedInit, kFlagStillInit or kFlagDynamicInit (0: rest)
  bool from_rest = false;    ///< the IMU's rest test (or the forced start) started it
  Vec3 gyro_drift = Vec3::Zero();  ///< from_rest: the gyro's fitted ramp [rad/s^2] (or zero)
  /// After a loss: the motion from the loss to the start of the alignment's window (zero for
  /// the starts at rest).
  Vec3 gap_W = Vec3::Zero();
};

class Initializer {
 public:
  /// `rig` must outlive the initializer.
  Initializer(const InitOptions& o, const Rig& rig, const ImuCalib& calib);

  /// The initializers of the policy at frame f, with the buffered IMU samples:
  /// initial_state() (no blind start after a loss: it would set v = 0 while moving), with the
  /// gyro ramp fit where `fit_gyro_drift`; then, for kAuto, the cameras' still test; then, for
  /// kDynamic and kAuto, the alignment (kAuto only once the IMU's rest test has a full window
  /// and fails it). `lost`: the state at the loss when re-initializing, else nullptr.
  std::optional<InitStart> try_start(const FrameObservations& f,
                                     const std::deque<ImuSample>& imu, TimeNs t_first_frame_ns,
                                     const ImuState* lost, bool fit_gyro_drift);
  /// Forgets the windows (at every (re-)initialization and loss).
  void clear();

 private:
  std::optional<InitStart> try_rest(const FrameObservations& f, const std::deque<ImuSample>& imu,
                                     TimeNs t_first_frame_ns, bool recovering,
                                     bool fit_gyro_drift);
  /// Adds the frame to the still window; whether its tracks stand still (still_test).
  bool still_at_rest(const FrameObservations& f);
  std::optional<InitStart> try_dynamic(const FrameObservations& f,
                                       const std::deque<ImuSample>& imu, const ImuState* lost);

  InitOptions opt_;
  const Rig& rig_;
  ImuCalib calib_;
  std::deque<InitFrame> frames_;  ///< the alignment's window
  std::deque<StillFrame> still_;  ///< the still test's window (kAuto)
};

}  // namespace vifault::vio
