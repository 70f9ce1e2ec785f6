#include "vifault/render/render_config.hpp"

#include <cmath>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/resources.hpp"

#ifndef VIFAULT_DEFAULT_SCENE
#error "VIFAULT_DEFAULT_SCENE must be defined by the build"
#endif

namespace vifault::render {

std::string to_string(GlBackend b) { return b == GlBackend::kEgl ? "egl" : "osmesa"; }

GlBackend gl_backend_from_string(const std::string& s) {
  if (s == "osmesa") return GlBackend::kOsmesa;
  if (s == "egl") return GlBackend::kEgl;
  throw InputError("render backend '" + s + "' is not known, expected 'osmesa' or 'egl'");
}

std::filesystem::path default_scene_path() {
  return find_resource("scenes/industrial_room/scene.json", VIFAULT_DEFAULT_SCENE);
}

std::vector<std::string> RenderConfig::validate() const {
  std::vector<std::string> p;
  if (backend != "osmesa" && backend != "egl") {
    p.push_back("backend '" + backend + "': expected 'osmesa' or 'egl'");
  }
  if (!(pinhole_scale >= 1.0 && pinhole_scale <= 4.0)) {
    p.push_back("pinhole_scale must be in [1, 4]");
  }
  if (msaa_samples != 0 && msaa_samples != 2 && msaa_samples != 4 && msaa_samples != 8) {
    p.push_back("msaa_samples must be 0, 2, 4 or 8");
  }
  if (warp_samples != 1 && warp_samples != 2) p.push_back("warp_samples must be 1 or 2");
  if (!(exposure_s > 0.0 && exposure_s <= 0.1)) p.push_back("exposure_s must be in (0, 0.1]");
  if (!(gain > 0.0 && gain <= 64.0)) p.push_back("gain must be in (0, 64]");
  if (!(vignetting >= 0.0 && vignetting < 1.0)) p.push_back("vignetting must be in [0, 1)");
  if (!(electrons_per_dn > 0.0 && std::isfinite(electrons_per_dn))) {
    p.push_back("electrons_per_dn must be > 0");
  }
  if (!(read_noise_dn >= 0.0 && read_noise_dn <= 50.0)) {
    p.push_back("read_noise_dn must be in [0, 50]");
  }
  if (motion_blur_subframes < 1 || motion_blur_subframes > 64) {
    p.push_back("motion_blur_subframes must be in [1, 64]");
  }
  if (!(near_m > 0.0 && far_m > near_m * 10.0)) {
    p.push_back("near_m must be > 0 and far_m > 10 * near_m");
  }
  return p;
}

RenderConfig parse_render_config(const Json& j, const std::string& source) {
  RenderConfig c;
  JsonReader r(j, source);
  r.get_enum("backend", c.backend, {"osmesa", "egl"});
  r.get("scene", c.scene);
  r.get_in("pinhole_scale", c.pinhole_scale, 1.0, 4.0);
  r.get("msaa_samples", c.msaa_samples);
  r.get("warp_samples", c.warp_samples);
  r.get("exposure_s", c.exposure_s);
  r.get("gain", c.gain);
  r.get("vignetting", c.vignetting);
  r.get("noise", c.noise);
  r.get("electrons_per_dn", c.electrons_per_dn);
  r.get("read_noise_dn", c.read_noise_dn);
  r.get_in("motion_blur_subframes", c.motion_blur_subframes, 1, 64);
  r.get("depth", c.depth);
  r.get("near_m", c.near_m);
  r.get("far_m", c.far_m);
  r.finish();
  throw_if_invalid(c.validate(), source, "render config");
  return c;
}

Json to_json(const RenderConfig& c) {
  Json j;
  j["backend"] = c.backend;
  j["scene"] = c.scene;
  j["pinhole_scale"] = c.pinhole_scale;
  j["msaa_samples"] = c.msaa_samples;
  j["warp_samples"] = c.warp_samples;
  j["exposure_s"] = c.exposure_s;
  j["gain"] = c.gain;
  j["vignetting"] = c.vignetting;
  j["noise"] = c.noise;
  j["electrons_per_dn"] = c.electrons_per_dn;
  j["read_noise_dn"] = c.read_noise_dn;
  j["motion_blur_subframes"] = c.motion_blur_subframes;
  j["depth"] = c.depth;
  j["near_m"] = c.near_m;
  j["far_m"] = c.far_m;
  return j;
}

}  // namespace vifault::render
