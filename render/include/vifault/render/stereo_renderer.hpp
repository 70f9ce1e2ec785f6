#pragma once
// Off-screen stereo renderer: renders each camera as a pinhole image with margin through
// OpenGL 3.3 core (OSMesa or EGL surfaceless), warps it to the distorted camera with a remap
// built from core's camera model (so the distortion is exact to the model), and applies the
// photometric model (vignetting, exposure and gain, shot and read noise).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"
#include "vifault/render/render_config.hpp"
#include "vifault/render/scene.hpp"

namespace vifault::render {

/// One rendered stereo frame. Images are CV_8UC1 at the cameras' resolution; depth maps (only
/// when RenderConfig::depth) are CV_16UC1, z along the optical axis in millimetres, 0 where
/// nothing was hit or z > 65.535 m.
struct StereoImages {
  cv::Mat left;
  cv::Mat right;
  cv::Mat depth0;
  cv::Mat depth1;
};

/// Wall-clock time of the stages of the last render() call [ms], both cameras together.
struct RenderTimings {
  double render_ms = 0.0;  ///< GL drawing and read-back
  double warp_ms = 0.0;    ///< pinhole -> distorted remap (and depth remap)
  double noise_ms = 0.0;   ///< vignetting, noise, quantization
};

/// The pinhole image rendered for one camera before the distortion warp.
struct PinholeView {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  ///< [px], (0, 0) the top-left pixel centre
};

class StereoRenderer {
 public:
  /// Loads config.scene (or the default room) and creates the GL context. Throws InputError for
  /// a bad config, scene or camera (a pixel with no ray through its lens), RuntimeFailure if no
  /// GL context can be made.
  StereoRenderer(const RenderConfig& config, const CameraCalib& cam0, const CameraCalib& cam1);
  /// Same with a scene already in memory (config.scene is ignored).
  StereoRenderer(const RenderConfig& config, Scene scene, const CameraCalib& cam0,
                 const CameraCalib& cam1);
  ~StereoRenderer();
  StereoRenderer(const StereoRenderer&) = delete;
  StereoRenderer& operator=(const StereoRenderer&) = delete;

  /// Renders both cameras at body pose T_W_B (T_W_C = T_W_B * T_B_C). frame_seed seeds the
  /// sensor noise (streams "render.noise.cam0/1"): the same arguments give the same bytes.
  /// Motion blur needs the pose over the exposure, so this overload renders without it.
  StereoImages render(const Pose& T_W_B, TimeNs t_ns, std::uint64_t frame_seed);
  /// With motion blur: sub-frames at poses T_W_B_at(t) for t spread over the exposure centred
  /// on t_ns (config.motion_blur_subframes of them).
  StereoImages render(const std::function<Pose(TimeNs)>& T_W_B_at, TimeNs t_ns,
                      std::uint64_t frame_seed);

  const RenderTimings& last_timings() const;
  const PinholeView& pinhole(int cam) const;
  const Scene& scene() const;
  const RenderConfig& config() const;
  /// "osmesa: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6".
  const std::string& gl_description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Creates a throw-away context of the backend and returns its description; RuntimeFailure with
/// the reason if the backend is unusable here.
std::string probe_gl_backend(GlBackend backend);

}  // namespace vifault::render
