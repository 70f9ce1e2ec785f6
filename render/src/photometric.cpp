#include "photometric.hpp"

#include <algorithm>
#include <cmath>

namespace vifault::render::detail {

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
          static_cast<float>(vifault::normal_quantile((i + 0.5) / 65536.0));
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
