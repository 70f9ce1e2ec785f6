// RENDERER HOOK: `vifault simulate` asks here for the stereo images of a sequence.
// The callback renders the stereo pair (and the depth maps with render.depth) of each camera
// frame; write_sequence() writes the PNGs and marks the sequence "has_images": true. Declared in
// app/cmd_simulate.cpp.
#include <memory>

#include "vifault/core/rng.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/simulate.hpp"

namespace vifault::app {

sim::ImageCallback simulate_image_source(const sim::SimulateConfig& cfg, const Sequence& seq,
                                         bool want_images);

sim::ImageCallback simulate_image_source(const sim::SimulateConfig& cfg, const Sequence& seq,
                                         bool want_images) {
  if (!want_images) return {};
  const auto rcfg = render::parse_render_config(cfg.render, "simulate config: key 'render'");
  auto renderer = std::make_shared<render::StereoRenderer>(rcfg, seq.cam0.calib, seq.cam1.calib);
  const std::uint64_t seed = cfg.seed;
  return [renderer, seed](std::size_t i, TimeNs t_ns, const Pose& T_W_B, sim::StereoFrame& out) {
    // Per-frame noise seed from the master seed and the frame index.
    std::uint64_t s = Rng::stream(seed, "render.frames").next_u64() ^
                      (0x9E3779B97F4A7C15ULL * (static_cast<std::uint64_t>(i) + 1));
    auto img = renderer->render(T_W_B, t_ns, splitmix64(s));
    out.left = std::move(img.left);
    out.right = std::move(img.right);
    out.depth0 = std::move(img.depth0);  // empty unless render.depth
    out.depth1 = std::move(img.depth1);
  };
}

}  // namespace vifault::app
