#include "image_ops.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

namespace vifault::faults::detail {

// Per-pixel Gaussian noise. Since the input is an integer, round(v + sigma n) = v + round(sigma n),
// so the rounded offsets are tabulated: n takes the 4096 equiprobable quantile midpoints of
// N(0, 1) (std 0.99984, tails to 3.67 sigma), drawn with 12 random bits per pixel. This is
// 20x faster than a Gaussian draw per pixel and indistinguishable after rounding to grey levels.
cv::Mat add_gaussian_noise(const cv::Mat& in, double sigma, Rng& rng) {
  CV_Assert(in.type() == CV_8UC1);
  constexpr int kBits = 12, kLevels = 1 << kBits;
  std::array<int, kLevels> off{};
  for (int k = 0; k < kLevels; ++k) {
    const double n = normal_quantile((k + 0.5) / kLevels);
    off[k] = static_cast<int>(std::clamp(std::nearbyint(sigma * n), -512.0, 512.0));
  }
  cv::Mat out(in.size(), CV_8UC1);
  std::uint64_t bits = 0;
  int left = 0;
  for (int r = 0; r < in.rows; ++r) {
    const std::uint8_t* src = in.ptr<std::uint8_t>(r);
    std::uint8_t* dst = out.ptr<std::uint8_t>(r);
    for (int c = 0; c < in.cols; ++c) {
      if (left == 0) {
        bits = rng.next_u64();
        left = 64 / kBits;
      }
      const int v = src[c] + off[bits & (kLevels - 1)];
      bits >>= kBits;
      --left;
      dst[c] = static_cast<std::uint8_t>(std::clamp(v, 0, 255));
    }
  }
  return out;
}

cv::Mat apply_exposure(const cv::Mat& in, double gain, double offset) {
  cv::Mat out;
  in.convertTo(out, CV_8U, gain, offset);  // saturate_cast rounds to nearest and clamps
  return out;
}

cv::Mat convolve(const cv::Mat& in, const cv::Mat& kernel_f32) {
  cv::Mat out;
  cv::filter2D(in, out, CV_8U, kernel_f32, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  return out;
}

cv::Mat motion_kernel(double length_px, double angle_deg) {
  const int taps = std::max(1, static_cast<int>(std::lround(length_px)));
  const int half = taps / 2;  // the largest |offset| after rounding
  const int size = 2 * half + 1;
  cv::Mat k = cv::Mat::zeros(size, size, CV_32F);
  const double a = angle_deg * std::numbers::pi / 180.0;
  for (int i = 0; i < taps; ++i) {
    const double s = i - 0.5 * (taps - 1);
    const int u = half + static_cast<int>(std::lround(s * std::cos(a)));
    const int v = half + static_cast<int>(std::lround(s * std::sin(a)));
    k.at<float>(v, u) += 1.0f;
  }
  return k / cv::sum(k)[0];
}

cv::Mat defocus_kernel(double radius_px) {
  const int half = static_cast<int>(std::ceil(radius_px));
  const int size = 2 * half + 1;
  cv::Mat k = cv::Mat::zeros(size, size, CV_32F);
  for (int v = -half; v <= half; ++v)
    for (int u = -half; u <= half; ++u)
      if (u * u + v * v <= radius_px * radius_px) k.at<float>(v + half, u + half) = 1.0f;
  return k / cv::sum(k)[0];
}

cv::Mat occlusion_mask(int width, int height, double fraction, int blobs, Rng& rng) {
  if (fraction >= 1.0) return cv::Mat(height, width, CV_8UC1, cv::Scalar(255));
  cv::Mat mask = cv::Mat::zeros(height, width, CV_8UC1);
  const double r = std::sqrt(fraction * width * height / (blobs * std::numbers::pi));
  for (int b = 0; b < blobs; ++b) {
    // Centres keep the disc inside the image where it fits.
    auto centre = [&](int extent) {
      const double lo = std::min(r, 0.5 * (extent - 1));
      const double hi = std::max(extent - 1 - r, 0.5 * (extent - 1));
      return rng.uniform(lo, hi);
    };
    const double cu = centre(width);
    const double cv_ = centre(height);
    // Pixel centres within r of the disc centre (exact area, no anti-aliasing).
    const int v0 = std::max(0, static_cast<int>(std::floor(cv_ - r)));
    const int v1 = std::min(height - 1, static_cast<int>(std::ceil(cv_ + r)));
    const int u0 = std::max(0, static_cast<int>(std::floor(cu - r)));
    const int u1 = std::min(width - 1, static_cast<int>(std::ceil(cu + r)));
    for (int v = v0; v <= v1; ++v) {
      std::uint8_t* m = mask.ptr<std::uint8_t>(v);
      for (int u = u0; u <= u1; ++u)
        if ((u - cu) * (u - cu) + (v - cv_) * (v - cv_) <= r * r) m[u] = 255;
    }
  }
  return mask;
}

cv::Mat apply_occlusion(const cv::Mat& in, const cv::Mat& mask, bool opaque, double value,
                        double blur_sigma_px) {
  cv::Mat out = in.clone();
  if (opaque) {
    out.setTo(cv::Scalar(std::lround(value)), mask);
  } else {
    cv::Mat blurred;
    cv::GaussianBlur(in, blurred, cv::Size(0, 0), blur_sigma_px, blur_sigma_px,
                     cv::BORDER_REPLICATE);
    blurred.copyTo(out, mask);
  }
  return out;
}

}  // namespace vifault::faults::detail
