// Fault-injection overhead on a 60 s EuRoC-like stream (1200 stereo frames of 752x480 at
// 20 Hz, 12000 IMU samples at 200 Hz). Each iteration builds an injector and runs the whole
// stream through it (construction and event logging included), so the per-frame figure is
// what a VIO run pays.
//   build-*/bench/bench_faults [--benchmark_filter=...]
// Counters: us_per_frame (camera faults), us_per_sample / ms_per_stream (IMU faults).
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "vifault/core/config.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/faults/injector.hpp"

using namespace vifault;

namespace {

constexpr int kFrames = 1200;
constexpr int kSamples = 12000;
constexpr TimeNs kT0 = 1403715273262142976LL;

struct Stream {
  std::vector<TimeNs> cam_t, imu_t;
  std::vector<ImuSample> imu;
  cv::Mat left, right;
};

const Stream& stream() {
  static const Stream s = [] {
    Stream r;
    Rng rng(1);
    for (int i = 0; i < kFrames; ++i) r.cam_t.push_back(kT0 + i * 50000000LL);
    for (int i = 0; i < kSamples; ++i) {
      ImuSample m;
      m.t_ns = kT0 + i * 5000000LL;
      m.omega_B = Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian()) * 0.1;
      m.a_B = Vec3(0.0, 0.0, 9.81);
      r.imu.push_back(m);
      r.imu_t.push_back(m.t_ns);
    }
    r.left = cv::Mat(480, 752, CV_8UC1);
    r.right = cv::Mat(480, 752, CV_8UC1);
    cv::randu(r.left, 0, 256);
    cv::randu(r.right, 0, 256);
    return r;
  }();
  return s;
}

faults::FaultPlan plan(const std::string& faults_json) {
  return faults::parse_fault_plan(parse_json_text(R"({"seed": 1, "faults": [)" + faults_json + "]}", "bench"),
                                  "bench");
}

// Non-pixel camera faults: the paper's drops plus time faults, all active over the stream.
const char* kCameraMeta = R"(
  {"id": "blackout", "type": "camera_drop", "start": {"frame": 500}, "duration": {"frames": 50}},
  {"id": "rnd", "type": "camera_random_drop", "probability": 0.1, "start": {"frame": 0}, "duration": "end"},
  {"id": "lat", "type": "camera_time_offset", "offset_s": 0.002, "start": {"frame": 0}, "duration": "end"},
  {"id": "jit", "type": "camera_jitter", "sigma_s": 0.001, "start": {"frame": 0}, "duration": "end"},
  {"id": "frz", "type": "camera_freeze", "start": {"frame": 900}, "duration": {"frames": 20}})";

void run_frames(benchmark::State& state, const faults::FaultPlan& p, int frames) {
  const Stream& s = stream();
  for (auto _ : state) {
    faults::FaultInjector inj(p, s.cam_t, s.imu_t, ImuCalib{});
    for (int i = 0; i < frames; ++i) {
      StereoFrame f{s.cam_t[static_cast<std::size_t>(i)], i, s.left, s.right};
      inj.apply_frame(f);
      benchmark::DoNotOptimize(f.left.data);
    }
    benchmark::DoNotOptimize(inj.events().size());
  }
  state.counters["us_per_frame"] = benchmark::Counter(
      static_cast<double>(frames) * 1e-6, benchmark::Counter::kIsIterationInvariantRate |
                                              benchmark::Counter::kInvert);
}

void BM_FramesNoFaults(benchmark::State& state) { run_frames(state, plan(""), kFrames); }
void BM_FramesCameraMeta(benchmark::State& state) { run_frames(state, plan(kCameraMeta), kFrames); }
// The paper's combined case (10% random drop + 5x IMU noise), camera side.
void BM_FramesPaperCombined(benchmark::State& state) {
  run_frames(state, plan(R"({"id": "rnd", "type": "camera_random_drop", "probability": 0.1, "start": {"frame": 0}, "duration": "end"},
    {"id": "amp", "type": "imu_noise", "factor": 5, "start": {"time_s": 25}, "duration": {"samples": 200}})"), kFrames);
}
// Pixel faults on every frame of both cameras (fewer frames per iteration: they are slower).
void BM_FramesPixel(benchmark::State& state, const char* fault) {
  run_frames(state, plan(fault), 40);
}

void run_imu(benchmark::State& state, const faults::FaultPlan& p) {
  const Stream& s = stream();
  for (auto _ : state) {
    faults::FaultInjector inj(p, s.cam_t, s.imu_t, ImuCalib{});
    const auto out = inj.apply_imu(s.imu);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["us_per_sample"] = benchmark::Counter(
      static_cast<double>(kSamples) * 1e-6,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_ImuNoFaults(benchmark::State& state) { run_imu(state, plan("")); }
void BM_ImuAll(benchmark::State& state) {
  run_imu(state, plan(R"(
    {"id": "n", "type": "imu_noise", "factor": 5, "start": {"sample": 0}, "duration": "end"},
    {"id": "d", "type": "imu_bias_drift", "gyro_rate": 0.01, "start": {"sample": 0}, "duration": "end"},
    {"id": "sp", "type": "imu_spike", "probability": 0.01, "gyro_magnitude": 1, "start": {"sample": 0}, "duration": "end"},
    {"id": "gap", "type": "imu_dropout", "start": {"sample": 5000}, "duration": {"samples": 200}},
    {"id": "j", "type": "imu_jitter", "sigma_s": 0.0001, "start": {"sample": 0}, "duration": "end"})"));
}

}  // namespace

BENCHMARK(BM_FramesNoFaults)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FramesCameraMeta)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FramesPaperCombined)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FramesPixel, noise_sigma10,
                  R"({"id": "n", "type": "camera_noise", "sigma": 10, "start": {"frame": 0}, "duration": "end"})")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FramesPixel, blur_motion9,
                  R"({"id": "b", "type": "camera_blur", "length_px": 9, "start": {"frame": 0}, "duration": "end"})")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FramesPixel, occlusion_opaque,
                  R"({"id": "o", "type": "camera_occlusion", "fraction": 0.2, "start": {"frame": 0}, "duration": "end"})")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FramesPixel, exposure,
                  R"({"id": "e", "type": "camera_exposure", "gain": 1.5, "start": {"frame": 0}, "duration": "end"})")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ImuNoFaults)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ImuAll)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
