#pragma once
// The lens-distortion warp of one camera: distorted output image from its pinhole render.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/render/stereo_renderer.hpp"

namespace vifault::render::detail {

/// Pinhole coordinates of the s x s sub-samples of every output pixel, through core's
/// unproject (exact to the model): sub-sample (i, j) of pixel (u, v) sits at
/// (u + (i + 0.5) / s - 0.5, v + (j + 0.5) / s - 0.5) and goes to (s v + j, s u + i) of the
/// CV_32FC1 maps. Throws InputError naming `camera` where a pixel cannot be unprojected.
void build_warp_maps(const CameraModel& model, const PinholeView& pin, int s,
                     const std::string& camera, cv::Mat& map_x, cv::Mat& map_y);

/// One view of a multi-view (cube map) render: a pinhole looking along the z axis of R_C_F (its
/// frame in the camera's), drawn at rows [y0, y0 + pin.height) of one atlas image.
struct ViewFace {
  PinholeView pin;
  Mat3 R_C_F = Mat3::Identity();
  int y0 = 0;
  int axis = 0;  ///< cube face: 0..5 for +z, +x, -x, +y, -y, -z
};

/// Faces of a cube map around the camera (axes +z, +x, -x, +y, -y, -z, each cropped to the rays
/// that fall on it) covering every ray of the sub-samples s = 1 and s = `samples` of the image,
/// through CameraModel::ray at any angle the lens sees; focal length `focal` [px] on every face.
/// A ray goes to the face of its largest component. Faces stacked top to bottom in the atlas.
/// Throws InputError naming `camera` where a pixel has no ray.
std::vector<ViewFace> plan_cube_faces(const CameraModel& model, double focal, int samples,
                                      const std::string& camera);

/// As build_warp_maps, into the atlas of `faces` (plan_cube_faces with the same model and s).
void build_cube_warp_maps(const CameraModel& model, const std::vector<ViewFace>& faces, int s,
                          const std::string& camera, cv::Mat& map_x, cv::Mat& map_y);

/// Output pixel = mean of its s x s (s = 1 or 2) bilinear samples of the pinhole image, with the
/// same pixels as cv::remap on the fixed-point maps of cv::convertMaps(map_x, map_y, CV_16SC2)
/// (INTER_LINEAR, BORDER_CONSTANT 0: 1/32 px positions, weights summing to 1024, each sample
/// rounded to 8 bits) followed, for s = 2, by cv::resize INTER_AREA, which for an exact halving
/// is (a + b + c + d + 2) >> 2. One pass over positions and weights precomputed per output
/// pixel: no 2x intermediate image, about twice as fast as the two OpenCV calls.
class LensWarp {
 public:
  LensWarp() = default;
  /// map_x, map_y as build_warp_maps writes them (s H x s W) for a pinhole image of `pinhole`.
  LensWarp(const cv::Mat& map_x, const cv::Mat& map_y, int s, cv::Size pinhole);

  /// The distorted CV_8UC1 image (W x H) of a CV_8UC1 pinhole image of the size given above.
  cv::Mat apply(const cv::Mat& pinhole_8u) const;

 private:
  /// One output pixel whose samples' 2 x 2 neighbourhoods all lie inside the pinhole image.
  struct Pixel {
    std::int32_t base = 0;     ///< offset of sample 0's top-left neighbour
    std::int16_t rel[3] = {};  ///< offsets of samples 1..3 relative to base
    std::uint8_t fx[4] = {};   ///< sub-pixel x of each sample [1/32 px]
    std::uint8_t fy[4] = {};   ///< sub-pixel y [1/32 px]
  };
  /// A sample of an output pixel near the border (neighbours outside count as 0).
  struct BorderSample {
    std::int32_t x = 0, y = 0;
    std::uint8_t fx = 0, fy = 0;
  };
  int s_ = 1;
  cv::Size out_, pin_;
  std::vector<Pixel> px_;                    ///< row-major, W * H
  std::vector<std::int32_t> border_index_;   ///< output pixels computed from border_
  std::vector<BorderSample> border_;         ///< s * s samples per such pixel
};

}  // namespace vifault::render::detail
