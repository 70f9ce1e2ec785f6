// Simulator timing: 60 s of xr_walk IMU + ground truth (12001 samples at 200 Hz), trajectory
// evaluation alone, and the whole in-memory sequence with the EuRoC writer.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "vifault/sim/simulate.hpp"

using namespace vifault;
using namespace vifault::sim;

static void BM_SynthesizeImu60s(benchmark::State& st) {
  const SimulateConfig cfg;  // 60 s, 200 Hz, xr_walk
  const auto traj = make_trajectory(cfg);
  const std::size_t n = imu_sample_count(cfg);
  for (auto _ : st) {
    auto s = synthesize_imu(*traj, cfg.imu, cfg.seed, cfg.start_time_ns, n, true);
    benchmark::DoNotOptimize(s.imu.data());
  }
  st.counters["samples"] = static_cast<double>(n);
}
BENCHMARK(BM_SynthesizeImu60s)->Unit(benchmark::kMillisecond);

static void BM_SimulateSequence60s(benchmark::State& st) {
  const SimulateConfig cfg;
  for (auto _ : st) {
    Sequence s = simulate_sequence(cfg);  // includes building the xr_walk plan
    benchmark::DoNotOptimize(s.imu.data());
  }
}
BENCHMARK(BM_SimulateSequence60s)->Unit(benchmark::kMillisecond);

static void BM_XrWalkEval(benchmark::State& st) {
  XrWalkParams p;
  const auto traj = make_xr_walk(p);
  TimeNs t = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(traj->at(t));
    t = (t + 5'000'000) % traj->t_end_ns();
  }
}
BENCHMARK(BM_XrWalkEval);

static void BM_WriteSequence60s(benchmark::State& st) {
  const SimulateConfig cfg;
  const Sequence s = simulate_sequence(cfg);
  const auto dir = std::filesystem::temp_directory_path() / "vifault_bench_sim";
  for (auto _ : st) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    write_sequence(dir, s, cfg);
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_WriteSequence60s)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
