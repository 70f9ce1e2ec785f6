#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "../../render/src/lens_warp.hpp"
#include "vifault/core/camera.hpp"

using namespace vifault;

namespace {
// What the renderer did before LensWarp: OpenCV's fixed-point remap, then an area halving.
cv::Mat opencv_warp(const cv::Mat& pin, const cv::Mat& mx, const cv::Mat& my, int s) {
  cv::Mat m1, m2, out;
  cv::convertMaps(mx, my, m1, m2, CV_16SC2, false);
  cv::remap(pin, out, m1, m2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  if (s > 1) {
    cv::Mat fine = out;
    cv::resize(fine, out, cv::Size(fine.cols / s, fine.rows / s), 0, 0, cv::INTER_AREA);
  }
  return out;
}
}  // namespace

TEST_CASE("lens warp: the same pixels as cv::remap on fixed-point maps plus INTER_AREA") {
  const CameraModel model = euroc_cam0().model;
  render::PinholeView pin;
  pin.fx = model.intrinsics()[0];
  pin.fy = model.intrinsics()[1];
  pin.cx = 1.1 * pin.fx + 1;
  pin.cy = 0.76 * pin.fy + 1;
  pin.width = static_cast<int>(2.2 * pin.fx) + 3;
  pin.height = static_cast<int>(1.5 * pin.fy) + 3;
  cv::Mat pinhole(pin.height, pin.width, CV_8UC1);
  cv::setRNGSeed(7);
  cv::randu(pinhole, 0, 256);  // noise: every rounding shows
  pinhole.row(0).setTo(255);   // extremes at the border
  pinhole.col(pin.width - 1).setTo(255);
  for (const int s : {1, 2}) {
    CAPTURE(s);
    cv::Mat mx, my;
    render::detail::build_warp_maps(model, pin, s, "cam0", mx, my);
    const render::detail::LensWarp warp(mx, my, s, pinhole.size());
    const cv::Mat ours = warp.apply(pinhole);
    REQUIRE(ours.size() == cv::Size(model.width(), model.height()));
    CHECK(cv::norm(ours, opencv_warp(pinhole, mx, my, s), cv::NORM_INF) == 0);
    // Samples beyond the pinhole image (neighbours outside count as 0), partly and wholly.
    cv::Mat sx = mx * 1.3 - 0.15 * pin.width, sy = my * 1.3 - 0.15 * pin.height;
    const render::detail::LensWarp edge(sx, sy, s, pinhole.size());
    const cv::Mat ref = opencv_warp(pinhole, sx, sy, s);
    CHECK(cv::countNonZero(ref == 0) > 1000);  // the border path is exercised
    CHECK(cv::norm(edge.apply(pinhole), ref, cv::NORM_INF) == 0);
    // A view into a larger image warps its own pixels.
    cv::Mat big(pin.height + 4, pin.width + 8, CV_8UC1, cv::Scalar(9));
    pinhole.copyTo(big(cv::Rect(3, 2, pin.width, pin.height)));
    CHECK(cv::norm(warp.apply(big(cv::Rect(3, 2, pin.width, pin.height))), ours, cv::NORM_INF) == 0);
  }
}
