// Frontend timing per stereo frame (752x480, EuRoC rig with distortion, ~200 features) on a
// synthetic textured room corner rendered through core's camera model. OpenCV runs
// single-threaded (cv::setNumThreads(0)), as the run command does by default.
//   build-*/bench/bench_frontend [--benchmark_filter=...]
// Counters per track() call: wall median_ms / p99_ms, thread CPU time cpu_median_ms /
// cpu_p99_ms (robust to a loaded machine), mean features and stereo matches.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/time.hpp"
#include "vifault/vio/frontend.hpp"

using namespace vifault;

namespace {

cv::Mat make_texture(int S, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat low(S / 16, S / 16, CV_8UC1);
  for (int r = 0; r < low.rows; ++r)
    for (int c = 0; c < low.cols; ++c)
      low.at<std::uint8_t>(r, c) = std::uint8_t(rng.uniform_int(256));
  cv::Mat tex;
  cv::resize(low, tex, cv::Size(S, S), 0, 0, cv::INTER_CUBIC);
  for (int i = 0; i < S / 4; ++i) {
    const int x = int(rng.uniform_int(S)), y = int(rng.uniform_int(S));
    const int w = 6 + int(rng.uniform_int(S / 24)), h = 6 + int(rng.uniform_int(S / 24));
    cv::rectangle(tex, cv::Rect(x, y, w, h), cv::Scalar(double(rng.uniform_int(256))),
                  cv::FILLED);
  }
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  return tex;
}

/// A textured wall z = 2.5 m (world), 6 m wide, seen through `cam` at T_W_C.
cv::Mat render(const CameraModel& cam, const Pose& T_W_C, const cv::Mat& tex) {
  const int W = cam.width(), H = cam.height();
  cv::Mat mx(H, W, CV_32FC1, cv::Scalar(-10.f)), my(H, W, CV_32FC1, cv::Scalar(-10.f));
  const Mat3 R = T_W_C.R();
  const double half = 3.0, S = tex.cols;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      Vec2 m;
      if (!cam.unproject(Vec2(u, v), m)) continue;
      const Vec3 d = R * Vec3(m.x(), m.y(), 1.0);
      if (d.z() <= 1e-9) continue;
      const double t = (2.5 - T_W_C.p.z()) / d.z();
      const Vec3 x = T_W_C.p + t * d;
      mx.at<float>(v, u) = float((x.x() + half) / (2 * half) * S - 0.5);
      my.at<float>(v, u) = float((x.y() + half) / (2 * half) * S - 0.5);
    }
  cv::Mat out;
  cv::remap(tex, out, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  return out;
}

const std::vector<StereoFrame>& frames() {
  static const std::vector<StereoFrame> f = [] {
    const CameraCalib c0 = euroc_cam0(), c1 = euroc_cam1();
    const Pose T_C0_C1 = c0.T_B_C.inverse() * c1.T_B_C;
    const cv::Mat tex = make_texture(1536, 11);
    std::vector<StereoFrame> out;
    for (int k = 0; k < 40; ++k) {
      // A head-like wobble: ~8 px/frame of image motion.
      const double s = 0.15 * k;
      const Pose T_W_C0(Mat3(Eigen::AngleAxisd(0.08 * std::sin(s), Vec3::UnitY()) *
                             Eigen::AngleAxisd(0.05 * std::sin(0.7 * s), Vec3::UnitX())),
                        Vec3(0.2 * std::sin(0.5 * s), 0.05 * std::cos(s), 0.1 * std::sin(0.3 * s)));
      StereoFrame fr;
      fr.t_ns = 50'000'000LL * k;
      fr.index = k;
      fr.left = render(c0.model, T_W_C0, tex);
      fr.right = render(c1.model, T_W_C0 * T_C0_C1, tex);
      out.push_back(fr);
    }
    return out;
  }();
  return f;
}

void run(benchmark::State& state, const vio::FrontendConfig& cfg) {
  cv::setNumThreads(0);
  const auto& fr = frames();
  vio::StereoTracker tr(cfg, euroc_cam0(), euroc_cam1());
  std::vector<double> ms, cpu;
  double feats = 0, stereo = 0;
  // Ping-pong through the sequence so the motion stays smooth.
  const int n = int(fr.size());
  long long k = 0;
  for (auto _ : state) {
    const int period = 2 * (n - 1);
    const int p = int(k % period);
    const int i = p < n ? p : period - p;
    StereoFrame f = fr[i];
    f.t_ns = 50'000'000LL * k;
    f.index = k;
    const double c0 = thread_cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    auto o = tr.track(f);
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back(thread_cpu_ms() - c0);
    benchmark::DoNotOptimize(o);
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    feats += tr.stats().features;
    stereo += tr.stats().stereo_matched;
    ++k;
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  auto q = [](const std::vector<double>& v, double a) {
    return v[std::min(v.size() - 1, std::size_t(a * double(v.size())))];
  };
  state.counters["median_ms"] = q(ms, 0.5);
  state.counters["p99_ms"] = q(ms, 0.99);
  state.counters["cpu_median_ms"] = q(cpu, 0.5);
  state.counters["cpu_p99_ms"] = q(cpu, 0.99);
  state.counters["features"] = feats / double(k);
  state.counters["stereo"] = stereo / double(k);
}

// One benchmark per frontend variant: the default config with one edit.
using ConfigEdit = void (*)(vio::FrontendConfig&);
void BM_Frontend(benchmark::State& state, ConfigEdit edit) {
  vio::FrontendConfig c;
  edit(c);
  run(state, c);
}

// The fault monitors' image statistics (vio::image_statistics), part of every track() call: per
// stereo frame (both images).
void BM_ImageStatistics(benchmark::State& state) {
  const auto& fr = frames();
  std::size_t k = 0;
  for (auto _ : state) {
    const StereoFrame& f = fr[k++ % fr.size()];
    benchmark::DoNotOptimize(vio::image_statistics(f.left));
    benchmark::DoNotOptimize(vio::image_statistics(f.right));
  }
}

}  // namespace

BENCHMARK(BM_ImageStatistics)->Unit(benchmark::kMicrosecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Default, [](vio::FrontendConfig&) {})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
// The frontend before the short stereo search of matched tracks and the 13 px window.
BENCHMARK_CAPTURE(BM_Frontend, Previous, [](vio::FrontendConfig& c) {
  c.klt_window_px = 15;
  c.stereo_guided_levels = c.pyramid_levels;
})->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, FbCheck, [](vio::FrontendConfig& c) { c.klt_fb_check_px = 0.5; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, StereoFb, [](vio::FrontendConfig& c) { c.stereo_fb_check_px = 1.0; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
// Matched tracks' stereo KLT over the whole pyramid instead of the lowest two levels.
BENCHMARK_CAPTURE(BM_Frontend, StereoAllLevels,
                  [](vio::FrontendConfig& c) { c.stereo_guided_levels = c.pyramid_levels; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Win11, [](vio::FrontendConfig& c) { c.klt_window_px = 11; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Win15, [](vio::FrontendConfig& c) { c.klt_window_px = 15; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Win21, [](vio::FrontendConfig& c) { c.klt_window_px = 21; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, NoStereo, [](vio::FrontendConfig& c) { c.stereo = false; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Gftt, [](vio::FrontendConfig& c) { c.detector = "gftt"; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Frontend, Clahe, [](vio::FrontendConfig& c) { c.equalize = "clahe"; })
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);
BENCHMARK_MAIN();
