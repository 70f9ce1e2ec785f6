#pragma once
// Shared helpers of the backend tests: an analytic trajectory with exact IMU, and short
// in-memory sequences from the simulator.
#include <cmath>
#include <vector>

#include "sequence_util.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/simulate.hpp"
#include "vifault/vio/state.hpp"

namespace vifault::test {

/// Smooth analytic motion: p(t) sinusoids (about 1 m/s), R(t) = R_level Exp(phi(t)) with
/// sinusoidal phi. omega_B = R_level-free right Jacobian form: omega_B = Jr(phi) phi_dot.
struct AnalyticMotion {
  Mat3 R0 = (Mat3() << 0, 0, 1, 0, -1, 0, 1, 0, 0).finished();  // z fwd, x up
  vio::ImuState state(double t) const {
    vio::ImuState x;
    x.t_ns = s_to_ns(t);
    x.p_W_B = Vec3(1.5 * std::sin(0.6 * t), 1.2 * std::cos(0.5 * t), 1.6 + 0.1 * std::sin(1.7 * t));
    x.v_W_B = Vec3(0.9 * std::cos(0.6 * t), -0.6 * std::sin(0.5 * t), 0.17 * std::cos(1.7 * t));
    x.q_W_B = Quat(R0 * so3_exp(phi(t)));
    return x;
  }
  Vec3 phi(double t) const {
    return Vec3(0.3 * std::sin(0.9 * t), 0.2 * std::sin(1.3 * t + 0.5), 0.4 * std::sin(0.7 * t));
  }
  Vec3 phi_dot(double t) const {
    return Vec3(0.27 * std::cos(0.9 * t), 0.26 * std::cos(1.3 * t + 0.5), 0.28 * std::cos(0.7 * t));
  }
  Vec3 a_W(double t) const {
    return Vec3(-0.54 * std::sin(0.6 * t), -0.3 * std::cos(0.5 * t), -0.289 * std::sin(1.7 * t));
  }
  ImuSample ideal_imu(double t) const {
    ImuSample s;
    s.t_ns = s_to_ns(t);
    const vio::ImuState x = state(t);
    s.omega_B = so3_right_jacobian(phi(t)) * phi_dot(t);
    s.a_B = x.q_W_B.conjugate() * (a_W(t) - gravity_W());
    return s;
  }
};

}  // namespace vifault::test
