#pragma once
// Deterministic random numbers: xoshiro256++ seeded through SplitMix64, with our own Gaussian
// sampler (std::normal_distribution differs between standard libraries). Named sub-streams are
// derived from one master seed and the stream's name, so adding a new noise source never
// changes the draws of another.
#include <cstdint>
#include <string_view>

namespace vifault {

/// SplitMix64 step (Steele, Lea, Flood 2014); also used to expand seeds.
std::uint64_t splitmix64(std::uint64_t& state);
/// FNV-1a 64-bit hash of a name (stable across platforms).
std::uint64_t fnv1a64(std::string_view s);
/// Inverse of the standard normal CDF on (0, 1) (Acklam 2003, relative error below 1.2e-9);
/// used to tabulate Gaussian noise (one table lookup per pixel instead of a draw).
double normal_quantile(double p);

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0);
  /// Generator for the named stream of a master seed: Rng::stream(seed, "imu.noise").
  static Rng stream(std::uint64_t master_seed, std::string_view name);

  std::uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), unbiased (Lemire's method); n > 0.
  std::uint64_t uniform_int(std::uint64_t n);
  /// Standard normal N(0, 1) (Marsaglia polar method, spare value cached).
  double gaussian();
  double gaussian(double mean, double sigma) { return mean + sigma * gaussian(); }
  bool bernoulli(double p) { return uniform() < p; }

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace vifault
