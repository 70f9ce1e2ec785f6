#pragma once
// The IMU propagator: owns the buffer of IMU samples and propagates the filter state from its
// time to a frame time, step by step between samples (imu_step.hpp), with the values linearly
// interpolated at the interval's ends. Where the IMU is missing (no sample within
// imu_gap_max_s) it falls back to a constant-velocity step with inflated noise.
#include <cstdint>
#include <deque>
#include <optional>

#include "vifault/core/imu.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

class ImuPropagator {
 public:
  /// The noise densities of `noise` scaled by cfg.imu_noise_scale.
  ImuPropagator(const MsckfConfig& cfg, const ImuNoise& noise);

  /// Buffers one sample; a non-finite, out-of-range or out-of-order one is rejected (false, its
  /// flag set in `flags`). `t_state_ns`: the state's time once initialized (samples it no
  /// longer needs are dropped); nothing before (the buffer keeps the static-init window).
  bool add(const ImuSample& s, std::optional<TimeNs> t_state_ns, std::uint32_t& flags);
  /// The checks of add() alone (nothing buffered).
  bool acceptable(const ImuSample& s, std::uint32_t& flags) const;

  /// Propagates the IMU state, its first estimates and the covariance to t_ns (nothing if t_ns
  /// is not after the state time); records the IMU gaps and the fallback in h.
  void propagate(FilterState& s, TimeNs t_ns, FrameHealth& h);

  const std::deque<ImuSample>& samples() const { return imu_; }

  /// Multiplies the white-noise densities of the next propagations (>= 1; the fault
  /// monitors' measured noise ratio).
  void set_noise_inflation(double gyro, double accel);

 private:
  MsckfConfig cfg_;
  ImuNoise base_;   ///< the rig's densities times imu_noise_scale
  ImuNoise noise_;  ///< base_ with the inflation
  std::deque<ImuSample> imu_;
};

}  // namespace vifault::vio
