#pragma once
// The IMU step kernel: the mean and the error-state transition of one step (ImuPropagator in
// propagator.hpp strings the steps of a frame interval together).
//
// One step from t0 to t1 = t0 + dt with measured rates w0, w1 and specific forces a0, a1 at
// the two ends (trapezoidal scheme, second order):
//   R1 = R0 Exp((0.5 (w0 + w1) - bg) dt)
//   A0 = R0 (a0 - ba),  A1 = R1 (a1 - ba)           (world-frame specific force)
//   v1 = v0 + g dt + dt/2 (A0 + A1)
//   p1 = p0 + v0 dt + g dt^2 / 2 + dt^2/6 (2 A0 + A1)   (world acceleration linear in time)
// Phi is the exact Jacobian of this discrete map in the error state of state.hpp.
#include "vifault/core/imu.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::vio {

/// Correction of the first estimate at the start of a step (FEJ): the Jacobian is evaluated at
/// R0_fej and gets the terms that account for p0 - p0_fej and v0 - v0_fej (Li & Mourikis 2013).
struct FejStart {
  Quat q_W_B;
  Vec3 dp = Vec3::Zero();  ///< p0 - p0_fej [m]
  Vec3 dv = Vec3::Zero();  ///< v0 - v0_fej [m/s]
};

/// One trapezoidal IMU step. Updates x (time advanced by dt_s; t_ns is set by the caller) and
/// writes the state transition Phi and the discrete process noise Qd.
void imu_step(ImuState& x, const Vec3& w0, const Vec3& w1, const Vec3& a0, const Vec3& a1,
              double dt_s, const ImuNoise& noise, Mat15* Phi, Mat15* Qd,
              const FejStart* fej = nullptr);

/// Constant-velocity fallback step used when the IMU is missing: holds the velocity and the
/// angular rate w (measured, bias not yet removed), with inflated noise.
void fallback_step(ImuState& x, const Vec3& w, double dt_s, double sigma_acc, double sigma_gyro,
                   const ImuNoise& noise, Mat15* Phi, Mat15* Qd);

/// The map of the step only (no Jacobians), for numeric differentiation in tests.
ImuState imu_step_mean(const ImuState& x, const Vec3& w0, const Vec3& w1, const Vec3& a0,
                       const Vec3& a1, double dt_s);

}  // namespace vifault::vio
