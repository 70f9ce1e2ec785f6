#pragma once
// Short simulated test sequences (in memory), for the suites that link the simulator.
#include <cstdint>

#include "vifault/core/sequence.hpp"
#include "vifault/sim/simulate.hpp"

namespace vifault::test {

/// The default simulate config (xr_walk, EuRoC rig and IMU noise, 200 Hz ground truth),
/// shortened to `duration_s`, with master seed `seed` and `rest_s` motionless at the start (at
/// least 2 s; xr_walk's own default is 3 s).
inline sim::SimulateConfig short_config(double duration_s, std::uint64_t seed = 42,
                                        double rest_s = 2.0) {
  sim::SimulateConfig cfg;
  cfg.duration_s = duration_s;
  cfg.seed = seed;
  cfg.trajectory.xr_walk.rest_s = rest_s;
  return cfg;
}

/// The sequence of short_config (IMU, camera times, ground truth; no images).
inline Sequence short_sequence(double duration_s, std::uint64_t seed = 42, double rest_s = 2.0) {
  return sim::simulate_sequence(short_config(duration_s, seed, rest_s));
}

}  // namespace vifault::test
