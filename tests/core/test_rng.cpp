#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "vifault/core/rng.hpp"

using namespace vifault;

TEST_CASE("same seed, same stream; named streams are independent of each other") {
  Rng a(42), b(42), c(43);
  bool differ = false;
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    CHECK(x == b.next_u64());
    differ |= (x != c.next_u64());
  }
  CHECK(differ);
  Rng s1 = Rng::stream(7, "imu.noise"), s2 = Rng::stream(7, "imu.noise");
  Rng s3 = Rng::stream(7, "camera.noise");
  CHECK(s1.next_u64() == s2.next_u64());
  CHECK(s1.next_u64() != s3.next_u64());
}

TEST_CASE("known first outputs (guards against accidental changes to the generator)") {
  std::uint64_t st = 0;
  // SplitMix64 reference value for seed 0 (Vigna's splitmix64.c).
  CHECK(splitmix64(st) == 0xe220a8397b1dcdafULL);
}

TEST_CASE("gaussian sampler: mean 0, variance 1, kurtosis 3 within sampling error") {
  Rng r(9);
  const int n = 400000;
  double s1 = 0, s2 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.gaussian();
    s1 += x;
    s2 += x * x;
    s4 += x * x * x * x;
  }
  const double mean = s1 / n, var = s2 / n - mean * mean;
  CHECK(std::abs(mean) < 5.0 / std::sqrt(n));        // 5 sigma
  CHECK(std::abs(var - 1.0) < 5.0 * std::sqrt(2.0 / n));
  CHECK(std::abs(s4 / n - 3.0) < 5.0 * std::sqrt(96.0 / n));
}

TEST_CASE("uniform and uniform_int ranges") {
  Rng r(11);
  std::vector<int> hist(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const double u = r.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    const auto k = r.uniform_int(7);
    REQUIRE(k < 7);
    ++hist[k];
  }
  for (int h : hist) CHECK(std::abs(h - 10000) < 500);  // ~5 sigma
}

TEST_CASE("normal_quantile matches reference quantiles of N(0, 1)") {
  CHECK(normal_quantile(0.5) == doctest::Approx(0.0).epsilon(1e-12));
  CHECK(normal_quantile(0.975) == doctest::Approx(1.959963984540054).epsilon(1e-8));
  CHECK(normal_quantile(0.025) == doctest::Approx(-1.959963984540054).epsilon(1e-8));
  CHECK(normal_quantile(0.001) == doctest::Approx(-3.090232306167813).epsilon(1e-8));  // tail
  CHECK(normal_quantile(0.9999) == doctest::Approx(3.719016485455709).epsilon(1e-8));
}
