#pragma once
// Configuration of the stereo renderer (strict JSON, in-class defaults).
#include <filesystem>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"

namespace vifault::render {

enum class GlBackend { kOsmesa, kEgl };
std::string to_string(GlBackend b);
/// "osmesa" or "egl"; throws InputError otherwise.
GlBackend gl_backend_from_string(const std::string& s);

/// Photometric model. The shaded scene value L (albedo x irradiance, L = 1 is a white
/// surface under unit light) becomes the digital number
///   DN = 255 * L * gain * (exposure_s / 0.005) * vignette(r) + noise,
/// vignette(r) = 1 - vignetting * (r / r_corner)^2 with r the distance from the principal point
/// in the distorted image, noise ~ N(0, DN_clean / electrons_per_dn + read_noise_dn^2)
/// (shot noise, Gaussian approximation of Poisson, plus read noise), rounded and clamped to 0..255.
struct RenderConfig {
  std::string backend = "osmesa";  ///< "osmesa" (default) or "egl" (surfaceless)
  /// Scene: a scene JSON (see docs/render.md) or any assimp-readable model file. Empty: the
  /// default industrial room built with the project.
  std::string scene;
  /// Pinhole render density at the image centre relative to the output camera (>= 1).
  double pinhole_scale = 1.0;
  /// Samples per pixel of the pinhole render: 4 (default; edge anti-aliasing equivalent to 2x2
  /// supersampling, what keeps marker centroids within 0.15 px), 0 (off: about 1.6x faster,
  /// centroids off by up to 0.34 px), 2 or 8 where the GL supports them.
  int msaa_samples = 4;
  /// Warp samples per output pixel and axis (1 or 2): 2 averages 2x2 bilinear samples of the
  /// pinhole image per pixel, which anti-aliases the periphery where the barrel distortion
  /// compresses the pinhole image.
  int warp_samples = 2;
  double exposure_s = 0.005;  ///< exposure time [s]; motion blur spans it
  double gain = 1.0;          ///< analogue gain [-]
  double vignetting = 0.3;    ///< brightness loss at the image corners [0..1)
  bool noise = true;          ///< shot + read noise
  double electrons_per_dn = 20.0;  ///< conversion at gain 1 [e-/DN]; shot sigma^2 = DN / this * gain
  double read_noise_dn = 1.0;      ///< read noise sigma [DN]
  int motion_blur_subframes = 1;   ///< 1: off; n > 1 averages n poses over the exposure
  bool depth = false;              ///< also render depth maps (CV_16UC1, millimetres)
  double near_m = 0.05;            ///< near clip plane [m]
  double far_m = 100.0;            ///< far clip plane [m]

  /// Problems of this config, one per entry (empty if valid).
  std::vector<std::string> validate() const;
  /// Parses strictly (unknown keys are errors) and validates; throws InputError.
  static RenderConfig from_json(const Json& j, const std::string& source);
  Json to_json() const;
};

/// The default industrial room's scene JSON (built with the project).
std::filesystem::path default_scene_path();

}  // namespace vifault::render
