#pragma once
// Sensor model after the warp: vignetting, shot + read noise, quantization to 8 bits.
#include <array>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/rng.hpp"
#include "vifault/render/render_config.hpp"

namespace vifault::render::detail {

class NoiseModel {
 public:
  NoiseModel() = default;
  explicit NoiseModel(const RenderConfig& cfg);
  /// out = round(clamp(in * vignette + sigma(in * vignette) * n, 0, 255)), n ~ N(0, 1) drawn
  /// from rng (16 bits per sample through a 65536-entry quantile table, 4 samples per draw).
  cv::Mat apply(const cv::Mat& in_8u, const cv::Mat& vignette_32f, Rng& rng) const;

 private:
  bool enabled_ = false;
  std::array<float, 256> sigma_dn_{};  ///< noise sigma by clean DN
  std::vector<float> quantiles_;       ///< N(0, 1) at (i + 0.5) / 65536
};

/// Camera z [m] (CV_32FC1) to millimetres (CV_16UC1); 0 for z <= 0 or beyond 65.535 m.
cv::Mat depth_to_mm(const cv::Mat& z_m);

}  // namespace vifault::render::detail
