// Micro-benchmarks of the per-frame image work outside the GL draw, for a stereo pair (two
// 752 x 480 8-bit grey images rendered in the default room along the default xr_walk):
// - PNG encoding and decoding as vifault writes and reads them (core/png_io.hpp, libspng)
//   against OpenCV's codec with the zlib run-length strategy simulate used before;
//   bytes_per_image is the mean file size;
// - the lens-distortion warp of both cameras with the default 2 x 2 samples per pixel:
//   render's LensWarp against cv::remap on fixed-point maps + cv::resize INTER_AREA (same pixels).
// One core (cv::setNumThreads(0)).
#include <benchmark/benchmark.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../render/src/lens_warp.hpp"

#include "vifault/core/png_io.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;

namespace {

constexpr int kPairs = 8;

// kPairs stereo pairs of the default renderer, 2 s apart from t = 5 s.
struct Fixture {
  std::vector<render::StereoImages> pairs;
  render::PinholeView pin[2];
};
const Fixture& fixture() {
  static const Fixture f = [] {
    cv::setNumThreads(0);
    Fixture x;
    sim::SimulateConfig cfg;
    const auto traj = sim::make_trajectory(cfg);
    render::StereoRenderer r(render::RenderConfig{}, euroc_cam0(), euroc_cam1());
    for (int i = 0; i < kPairs; ++i) {
      const TimeNs t = traj->t_begin_ns() + (5 + 2 * i) * 1'000'000'000LL;
      x.pairs.push_back(r.render(traj->at(t).T_W_B, t, static_cast<std::uint64_t>(i)));
    }
    x.pin[0] = r.pinhole(0);
    x.pin[1] = r.pinhole(1);
    return x;
  }();
  return f;
}
const std::vector<render::StereoImages>& pairs() { return fixture().pairs; }

enum Codec { kOpenCvRle, kStored, kSmall };

std::vector<std::uint8_t> encode(const cv::Mat& m, int codec) {
  if (codec == kOpenCvRle) {
    std::vector<std::uint8_t> b;
    cv::imencode(".png", m, b, {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE});
    return b;
  }
  return encode_png(m, codec == kStored ? PngCompression::stored : PngCompression::small);
}

const char* codec_name(int c) {
  return c == kOpenCvRle ? "opencv_rle" : c == kStored ? "spng_stored" : "spng_small";
}

}  // namespace

static void BM_PngEncodePair(benchmark::State& st) {
  const int codec = static_cast<int>(st.range(0));
  const auto& p = pairs();
  std::size_t i = 0, bytes = 0, n = 0;
  for (auto _ : st) {
    const auto& s = p[i++ % p.size()];
    const auto a = encode(s.left, codec);
    const auto b = encode(s.right, codec);
    bytes += a.size() + b.size();
    n += 2;
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
  st.SetLabel(codec_name(codec));
  st.counters["bytes_per_image"] = static_cast<double>(bytes) / static_cast<double>(n);
}
BENCHMARK(BM_PngEncodePair)->Arg(kOpenCvRle)->Arg(kStored)->Arg(kSmall)->Unit(benchmark::kMillisecond);

// range(0): how the files were written; range(1): 0 = decode_png (libspng), 1 = cv::imdecode.
static void BM_PngDecodePair(benchmark::State& st) {
  const int codec = static_cast<int>(st.range(0));
  const bool opencv = st.range(1) == 1;
  std::vector<std::vector<std::uint8_t>> files;
  for (const auto& s : pairs()) {
    files.push_back(encode(s.left, codec));
    files.push_back(encode(s.right, codec));
  }
  std::size_t i = 0;
  for (auto _ : st) {
    for (int k = 0; k < 2; ++k) {
      const auto& f = files[i++ % files.size()];
      const cv::Mat m = opencv ? cv::imdecode(f, cv::IMREAD_UNCHANGED) : decode_png(f, "bench");
      benchmark::DoNotOptimize(m.data);
    }
  }
  st.SetLabel(std::string(codec_name(codec)) + (opencv ? " by cv::imdecode" : " by decode_png"));
}
BENCHMARK(BM_PngDecodePair)
    ->Args({kOpenCvRle, 1})
    ->Args({kOpenCvRle, 0})
    ->Args({kStored, 0})
    ->Args({kStored, 1})
    ->Args({kSmall, 0})
    ->Unit(benchmark::kMillisecond);

// range(0): 0 = cv::remap + cv::resize (before), 1 = LensWarp. Input: a pinhole-sized image
// of smoothed noise (the warp's cost does not depend on the content).
static void BM_WarpPair(benchmark::State& st) {
  const bool ours = st.range(0) == 1;
  const Fixture& f = fixture();
  const CameraCalib calib[2] = {euroc_cam0(), euroc_cam1()};
  cv::Mat pinhole[2], m1[2], m2[2];
  render::detail::LensWarp warp[2];
  for (int c = 0; c < 2; ++c) {
    pinhole[c].create(f.pin[c].height, f.pin[c].width, CV_8UC1);
    cv::randu(pinhole[c], 0, 256);
    cv::GaussianBlur(pinhole[c], pinhole[c], cv::Size(5, 5), 1.0);
    cv::Mat mx, my;
    render::detail::build_warp_maps(calib[c].model, f.pin[c], 2, "bench", mx, my);
    cv::convertMaps(mx, my, m1[c], m2[c], CV_16SC2, false);
    warp[c] = render::detail::LensWarp(mx, my, 2, pinhole[c].size());
  }
  for (auto _ : st) {
    for (int c = 0; c < 2; ++c) {
      cv::Mat out;
      if (ours) {
        out = warp[c].apply(pinhole[c]);
      } else {
        cv::Mat fine;
        cv::remap(pinhole[c], fine, m1[c], m2[c], cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
        cv::resize(fine, out, cv::Size(fine.cols / 2, fine.rows / 2), 0, 0, cv::INTER_AREA);
      }
      benchmark::DoNotOptimize(out.data);
    }
  }
  st.SetLabel(ours ? "LensWarp" : "cv::remap + cv::resize");
}
BENCHMARK(BM_WarpPair)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
