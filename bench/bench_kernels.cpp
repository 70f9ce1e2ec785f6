// Micro-benchmarks of the hot kernels not covered elsewhere: camera projection with its
// Jacobian (both distortion models) and one pyramidal KLT step for 200 points.
// (MSCKF update: bench_vio; Umeyama: bench_metrics.)
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/rng.hpp"

using namespace vifault;

static void BM_ProjectWithJacobian(benchmark::State& st) {
  const CameraModel cam =
      st.range(0) == 0 ? euroc_cam0().model
                       : CameraModel(752, 480, Vec4(460, 460, 376, 240), DistortionModel::kEquidistant,
                                     Vec4(-0.01, 0.02, -0.003, 0.001));
  Rng rng(1);
  std::vector<Vec3> pts;
  for (int i = 0; i < 1024; ++i) pts.emplace_back(rng.uniform(-1, 1), rng.uniform(-0.7, 0.7), rng.uniform(1, 5));
  std::size_t i = 0;
  for (auto _ : st) {
    Vec2 uv;
    Mat23 J;
    benchmark::DoNotOptimize(cam.project(pts[i++ & 1023], uv, &J));
    benchmark::DoNotOptimize(J);
  }
}
BENCHMARK(BM_ProjectWithJacobian)->Arg(0)->Arg(1);  // 0: radial-tangential, 1: equidistant

static void BM_KltStep200(benchmark::State& st) {
  Rng rng(2);
  cv::Mat a(480, 752, CV_8UC1);
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.cols; ++c) a.at<uchar>(r, c) = static_cast<uchar>(rng.uniform_int(256));
  cv::GaussianBlur(a, a, cv::Size(5, 5), 1.5);
  cv::Mat b;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 2.3, 0, 1, -1.7);
  cv::warpAffine(a, b, M, a.size());
  std::vector<cv::Point2f> p0, p1;
  for (int i = 0; i < 200; ++i) p0.emplace_back(40 + rng.uniform(0, 672), 40 + rng.uniform(0, 400));
  std::vector<uchar> status;
  std::vector<float> err;
  std::vector<cv::Mat> pa, pb;
  cv::buildOpticalFlowPyramid(a, pa, cv::Size(15, 15), 3);
  cv::buildOpticalFlowPyramid(b, pb, cv::Size(15, 15), 3);
  cv::setNumThreads(0);
  for (auto _ : st) {
    cv::calcOpticalFlowPyrLK(pa, pb, p0, p1, status, err, cv::Size(15, 15), 3);
    benchmark::DoNotOptimize(p1.data());
  }
}
BENCHMARK(BM_KltStep200)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
