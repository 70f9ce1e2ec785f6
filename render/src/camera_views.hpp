#pragma once
// The views that draw one camera of the rig: the one pinhole covering its lens, or a cube map's
// faces where no pinhole covers it or where the faces draw fewer pixels; their OpenGL
// projections; the lens's vignetting and warp maps.
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "lens_warp.hpp"
#include "vifault/core/camera.hpp"
#include "vifault/render/stereo_renderer.hpp"

namespace vifault::render::detail {

struct CameraViews {
  PinholeView pin;                  ///< the image drawn: the pinhole, or the atlas of faces
  std::vector<ViewFace> faces;      ///< one (the pinhole, unrotated) or a cube map's
  std::vector<Eigen::Matrix4f> proj;  ///< per face: face frame -> clip space of its viewport
  LensWarp warp;                    ///< bilinear warp, warp_samples^2 samples per pixel
  cv::Mat map_x, map_y;             ///< CV_32FC1, for nearest-neighbour depth remap
  cv::Mat vignette;                 ///< CV_32FC1 factor per output pixel
};

/// The one pinhole covering the distorted image (plus 2 px for the bilinear warp) at
/// pinhole_scale times the camera's focal length, from core's unproject(); none where the view
/// reaches beyond 75 degrees from the axis along an image axis, or beyond 90 anywhere.
std::optional<PinholeView> covering_pinhole(const CameraModel& model, double pinhole_scale);

/// Camera frame -> clip space of a pinhole image of p (OpenGL's y up: row v of the read-back
/// image is the pinhole's row v), depth range [near_m, far_m].
Eigen::Matrix4f gl_projection(const PinholeView& p, double near_m, double far_m);

/// The camera's views, projections, vignetting map and warp maps under `cfg`. Throws
/// InputError naming the camera where the drawn image would be too large or a pixel has no ray.
CameraViews plan_camera_views(const CameraCalib& calib, const RenderConfig& cfg);

}  // namespace vifault::render::detail
