#include "photometric.hpp"

#include <algorithm>
#include <cmath>

namespace vifault::render::detail {

double normal_quantile(double p) {
  // P. J. Acklam, "An algorithm for computing the inverse normal cumulative distribution
  // function" (2003): rational approximations on a central region and two tails.
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  if (p < p_low) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - p_low) return -normal_quantile(1 - p);
  const double q = p - 0.5;
  const double r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

NoiseModel::NoiseModel(const RenderConfig& cfg) : enabled_(cfg.noise) {
  // Electrons per DN fall with the gain, so shot noise in DN grows with it.
  const double e_per_dn = cfg.electrons_per_dn / cfg.gain;
  for (int dn = 0; dn < 256; ++dn) {
    sigma_dn_[static_cast<std::size_t>(dn)] = static_cast<float>(
        std::sqrt(dn / e_per_dn + cfg.read_noise_dn * cfg.read_noise_dn));
  }
  if (enabled_) {
    quantiles_.resize(65536);
    for (int i = 0; i < 65536; ++i) {
      quantiles_[static_cast<std::size_t>(i)] =
          static_cast<float>(normal_quantile((i + 0.5) / 65536.0));
    }
  }
}

cv::Mat NoiseModel::apply(const cv::Mat& in_8u, const cv::Mat& vignette_32f, Rng& rng) const {
  CV_Assert(in_8u.type() == CV_8UC1 && vignette_32f.type() == CV_32FC1 &&
            in_8u.size() == vignette_32f.size());
  cv::Mat out(in_8u.size(), CV_8UC1);
  const int n = in_8u.rows * in_8u.cols;
  const std::uint8_t* src = in_8u.ptr<std::uint8_t>(0);
  const float* vig = vignette_32f.ptr<float>(0);
  std::uint8_t* dst = out.ptr<std::uint8_t>(0);
  CV_Assert(in_8u.isContinuous() && vignette_32f.isContinuous());
  if (!enabled_) {
    for (int i = 0; i < n; ++i) {
      const float x = std::clamp(src[i] * vig[i], 0.f, 255.f);
      dst[i] = static_cast<std::uint8_t>(x + 0.5f);
    }
    return out;
  }
  const float* q = quantiles_.data();
  std::uint64_t bits = 0;
  for (int i = 0; i < n; ++i) {
    if ((i & 3) == 0) bits = rng.next_u64();
    const float g = q[bits & 0xffff];
    bits >>= 16;
    const float x = src[i] * vig[i];
    const float sigma = sigma_dn_[static_cast<std::size_t>(std::min(x, 255.f))];
    const float y = std::clamp(x + sigma * g, 0.f, 255.f);
    dst[i] = static_cast<std::uint8_t>(y + 0.5f);
  }
  return out;
}

cv::Mat depth_to_mm(const cv::Mat& z_m) {
  CV_Assert(z_m.type() == CV_32FC1);
  cv::Mat mm(z_m.size(), CV_16UC1);
  for (int r = 0; r < z_m.rows; ++r) {
    const float* z = z_m.ptr<float>(r);
    auto* d = mm.ptr<std::uint16_t>(r);
    for (int c = 0; c < z_m.cols; ++c) {
      const double v = std::round(static_cast<double>(z[c]) * 1000.0);
      d[c] = (z[c] > 0.f && v <= 65535.0) ? static_cast<std::uint16_t>(v) : 0;
    }
  }
  return mm;
}

}  // namespace vifault::render::detail
