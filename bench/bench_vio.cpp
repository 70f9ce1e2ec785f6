// MSCKF filter time per stereo frame (propagation + clone + landmark and window updates +
// marginalization) on simulated stereo tracks (100 or 200 per frame) along a 30 s xr_walk:
// the default config (13 clones, up to 20 SLAM landmarks) and with 11 clones.
//   build-*/bench/bench_vio     (VIFAULT_BENCH_MSCKF='{"max_slam_landmarks": 0}' for others)
// Counters: per-frame wall median_ms / p90_ms / p99_ms / max_ms and thread CPU cpu_median_ms,
// mean features used per update. BM_FaultMonitor: the fault monitors alone (part of every
// frame above) per stereo frame: its IMU samples and the frame's observations.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <vector>

#include <benchmark/benchmark.h>

#include "vifault/core/allocator.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/time.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/sim/simulate.hpp"
#include "vifault/vio/msckf.hpp"
#include "../vio/src/msckf/fault_monitor.hpp"

using namespace vifault;

namespace {

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

/// The default config, or VIFAULT_BENCH_MSCKF (a JSON object parsed like a config file).
vio::MsckfConfig msckf_config() {
  const char* v = std::getenv("VIFAULT_BENCH_MSCKF");
  return v ? vio::parse_msckf_config(parse_json_text(v, "VIFAULT_BENCH_MSCKF"), "VIFAULT_BENCH_MSCKF")
           : vio::MsckfConfig();
}

/// The 30 s xr_walk and its simulated stereo tracks (n per frame, seed 1).
Sequence walk_30s() {
  sim::SimulateConfig sc;
  sc.duration_s = 30.0;
  sc.trajectory.xr_walk.duration_s = 30.0;
  return sim::simulate_sequence(sc);
}
sim::FeatureSimOutput walk_tracks(const Sequence& seq, int n) {
  sim::FeatureSimConfig fc;
  fc.target_tracks = n;
  return sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib,
                                fc, 1);
}

void BM_MsckfFrame(benchmark::State& state) {
  const Sequence seq = walk_30s();
  const auto tracks = walk_tracks(seq, static_cast<int>(state.range(0)));
  std::vector<double> wall, cpu;
  double used = 0;
  int updates = 0;
  for (auto _ : state) {
    vio::MsckfConfig mc = msckf_config();
    if (state.range(1) > 0) mc.max_clones = static_cast<int>(state.range(1));
    vio::Msckf f(mc, seq.cam0.calib, seq.cam1.calib, seq.imu_calib);
    const auto& g = seq.groundtruth.front();
    vio::ImuState x0;
    x0.t_ns = seq.cam0.t_ns.front();
    Pose T;
    sim::pose_at(seq.groundtruth, x0.t_ns, T);
    x0.q_W_B = T.q;
    x0.p_W_B = T.p;
    x0.bg = g.bg;
    x0.ba = g.ba;
    f.initialize(x0);
    std::size_t k = 0;
    for (const auto& fr : tracks.frames) {
      for (; k < seq.imu.size() && seq.imu[k].t_ns <= fr.t_ns; ++k) f.add_imu(seq.imu[k]);
      const double c0 = thread_cpu_ms();
      const auto t0 = std::chrono::steady_clock::now();
      const auto r = f.process_frame(fr);
      const double w =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (static_cast<int>(f.state().clones.size()) >= f.config().max_clones) {  // full window only
        wall.push_back(w);
        cpu.push_back(thread_cpu_ms() - c0);
        used += r.health.n_used;
        ++updates;
      }
    }
  }
  state.counters["median_ms"] = quantile(wall, 0.5);
  state.counters["p90_ms"] = quantile(wall, 0.9);
  state.counters["p99_ms"] = quantile(wall, 0.99);
  state.counters["max_ms"] = quantile(wall, 1.0);
  state.counters["cpu_median_ms"] = quantile(cpu, 0.5);
  state.counters["features_used"] = used / std::max(1, updates);
}

void BM_FaultMonitor(benchmark::State& state) {
  const Sequence seq = walk_30s();
  const auto tracks = walk_tracks(seq, static_cast<int>(state.range(0)));
  std::vector<double> wall;
  for (auto _ : state) {
    vio::FaultMonitor m(vio::ResilienceConfig{}, seq.imu_calib, 1.0);
    std::size_t k = 0;
    for (const auto& fr : tracks.frames) {
      const auto t0 = std::chrono::steady_clock::now();
      double gain = 1.0;
      for (; k < seq.imu.size() && seq.imu[k].t_ns <= fr.t_ns; ++k)
        benchmark::DoNotOptimize(m.on_imu(seq.imu[k], gain));
      m.begin_frame(fr.t_ns);
      m.frame_propagated();
      vio::FrameEvidence e{fr};
      e.initialized = true;
      e.dtheta_B = Vec3::Constant(1e-5);
      e.dv_B = Vec3::Constant(1e-4);
      e.dt_s = 0.05;
      e.expected_px = 3.0;
      e.clean_imu = true;
      m.end_frame(e);
      benchmark::DoNotOptimize(m.verdicts());
      wall.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  state.counters["median_ms"] = quantile(wall, 0.5);
  state.counters["p99_ms"] = quantile(wall, 0.99);
  state.counters["max_ms"] = quantile(wall, 1.0);
}

}  // namespace

BENCHMARK(BM_FaultMonitor)->Arg(100)->Arg(200)->Iterations(1)->Unit(benchmark::kMillisecond);
// Args: tracks per frame, clones (0: the config's).
BENCHMARK(BM_MsckfFrame)
    ->Args({100, 0})
    ->Args({200, 0})
    ->Args({200, 11})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
int main(int argc, char** argv) {
  vifault::tune_allocator_for_filtering();  // as the vifault binary does
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
