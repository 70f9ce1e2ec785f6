// Metrics benchmarks: Umeyama on N points, and a full evaluation (association, se3 ATE, RPE)
// of a 100 000-pose trajectory.
#include <benchmark/benchmark.h>

#include <cmath>

#include "vifault/core/rng.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;

namespace {

std::vector<StampedPose> trajectory(std::size_t n, double rate_hz) {
  std::vector<StampedPose> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    out[i].t_ns = 1'000'000'000LL + static_cast<TimeNs>(std::llround(t * 1e9));
    out[i].T.p = Vec3(2.0 * std::cos(0.3 * t), 1.5 * std::sin(0.4 * t), 1.2 + 0.4 * std::sin(0.7 * t));
    out[i].T.q = quat_exp(Vec3(0.3 * std::sin(0.2 * t), 0.2 * std::cos(0.3 * t), 0.5 * t));
  }
  return out;
}

std::vector<StampedPose> noisy(const std::vector<StampedPose>& ref) {
  auto est = ref;
  Rng rng(1);
  const Pose T(quat_exp(Vec3(0.1, 0.2, 0.3)), Vec3(1.0, 2.0, 3.0));
  for (auto& sp : est) {
    sp.T.p += 0.02 * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    sp.T = T * sp.T;
  }
  return est;
}

void BM_Umeyama(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  Rng rng(2);
  std::vector<Vec3> a(n), b(n);
  const Mat3 R = so3_exp(Vec3(0.3, -0.2, 1.0));
  for (std::size_t i = 0; i < n; ++i) {
    a[i] = Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    b[i] = 1.1 * R * a[i] + Vec3(1, 2, 3);
  }
  for (auto _ : state) benchmark::DoNotOptimize(metrics::umeyama(a, b, true));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Umeyama)->Arg(1000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// Whole evaluation of 100 000 poses (200 Hz, 500 s): association, se3 ATE, RPE 1f and 1s,
// growth; range(1) = 1 adds sim3 + posyaw + RPE 1m and all pairs.
void BM_Evaluate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto ref = trajectory(n, 200.0);
  const auto est = noisy(ref);
  metrics::EvalOptions o;
  if (state.range(1)) {
    o.align = {"se3", "sim3", "posyaw"};
    o.rpe_deltas = {"1f", "1s", "1m"};
    o.rpe_all_pairs = true;
  }
  for (auto _ : state) benchmark::DoNotOptimize(metrics::evaluate(est, ref, o));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Evaluate)->Args({100000, 0})->Args({100000, 1})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
