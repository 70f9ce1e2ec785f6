// Micro-benchmarks of the image I/O of a stereo pair (two 752 x 480 8-bit grey images rendered
// in the default room along the default xr_walk): PNG encoding and decoding as vifault writes
// and reads them (core/png_io.hpp, libspng) against OpenCV's codec with the zlib run-length
// strategy that simulate used before. One core; bytes_per_image is the mean file size.
#include <benchmark/benchmark.h>

#include <opencv2/imgcodecs.hpp>

#include "vifault/core/png_io.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;

namespace {

constexpr int kPairs = 8;

// kPairs stereo pairs of the default renderer, 2 s apart from t = 5 s.
const std::vector<render::StereoImages>& pairs() {
  static const std::vector<render::StereoImages> p = [] {
    sim::SimulateConfig cfg;
    const auto traj = sim::make_trajectory(cfg);
    render::StereoRenderer r(render::RenderConfig{}, euroc_cam0(), euroc_cam1());
    std::vector<render::StereoImages> out;
    for (int i = 0; i < kPairs; ++i) {
      const TimeNs t = traj->t_begin_ns() + (5 + 2 * i) * 1'000'000'000LL;
      out.push_back(r.render(traj->at(t).T_W_B, t, static_cast<std::uint64_t>(i)));
    }
    return out;
  }();
  return p;
}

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

BENCHMARK_MAIN();
