#include "vifault/render/render_config.hpp"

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

namespace {

/// Every key of RenderConfig, in the order of to_json.
const ConfigKeys<RenderConfig>& render_keys() {
  using C = RenderConfig;
  static const ConfigKeys<C> keys = [] {
    ConfigKeys<C> k;
    k.text("backend", &C::backend, {"osmesa", "egl"})
        .text("scene", &C::scene)
        .number("pinhole_scale", &C::pinhole_scale, Bounds::in(1.0, 4.0))
        .integer("msaa_samples", &C::msaa_samples, Bounds::in(0, 8))
        .integer("warp_samples", &C::warp_samples, Bounds::in(1, 2))
        .number("exposure_s", &C::exposure_s, Bounds::above_to(0.0, 0.1), "s")
        .number("gain", &C::gain, Bounds::above_to(0.0, 64.0))
        .number("vignetting", &C::vignetting, Bounds::from_below(0.0, 1.0))
        .flag("noise", &C::noise)
        .number("electrons_per_dn", &C::electrons_per_dn, Bounds::positive().finite_only(),
                "e-/DN")
        .number("read_noise_dn", &C::read_noise_dn, Bounds::in(0.0, 50.0), "DN")
        .integer("motion_blur_subframes", &C::motion_blur_subframes, Bounds::in(1, 64))
        .flag("depth", &C::depth)
        .number("near_m", &C::near_m, Bounds::positive(), "m")
        .number("far_m", &C::far_m, Bounds::any(), "m");
    return k;
  }();
  return keys;
}

}  // namespace

std::vector<std::string> RenderConfig::validate() const {
  std::vector<std::string> p;
  render_keys().check(*this, p);
  if (msaa_samples != 0 && msaa_samples != 2 && msaa_samples != 4 && msaa_samples != 8)
    p.push_back("msaa_samples must be 0, 2, 4 or 8");
  if (!(far_m > near_m * 10.0)) p.push_back("far_m must be > 10 * near_m");
  return p;
}

RenderConfig parse_render_config(const Json& j, const std::string& source) {
  RenderConfig c;
  JsonReader r(j, source);
  render_keys().read(r, c);
  r.finish();
  throw_if_invalid(c.validate(), source, "render config");
  return c;
}

Json to_json(const RenderConfig& c) {
  Json j;
  render_keys().write(c, j);
  return j;
}

}  // namespace vifault::render
