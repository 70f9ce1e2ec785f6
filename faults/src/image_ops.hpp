#pragma once
// Pixel operations of the camera faults (internal to faults/). Every function returns a new
// image and leaves its input untouched. Images are CV_8UC1.
#include <opencv2/core/mat.hpp>

#include "vifault/core/rng.hpp"

namespace vifault::faults::detail {

/// out = clamp(round(in + sigma * n), 0, 255), n ~ N(0, 1) independent per pixel.
cv::Mat add_gaussian_noise(const cv::Mat& in, double sigma, Rng& rng);
/// out = saturate(round(gain * in + offset)).
cv::Mat apply_exposure(const cv::Mat& in, double gain, double offset);
/// Convolution with a normalised kernel (border replicated).
cv::Mat convolve(const cv::Mat& in, const cv::Mat& kernel_f32);
/// Motion blur kernel: `length_px` taps along direction `angle_deg` (0 = +u), centred.
cv::Mat motion_kernel(double length_px, double angle_deg);
/// Defocus kernel: uniform disc of radius `radius_px`.
cv::Mat defocus_kernel(double radius_px);
/// Mask (255 inside) of `blobs` discs with total area fraction * image area (discs may overlap
/// or be cut by the border when large); fraction >= 1 covers the whole image.
cv::Mat occlusion_mask(int width, int height, double fraction, int blobs, Rng& rng);
/// Inside the mask: the constant `value` (opaque) or the image blurred with a Gaussian of
/// std blur_sigma_px (blur).
cv::Mat apply_occlusion(const cv::Mat& in, const cv::Mat& mask, bool opaque, double value,
                        double blur_sigma_px);

}  // namespace vifault::faults::detail
