// RENDERER HOOK: `vifault simulate` asks here for the stereo images of a sequence.
// The renderer engineer replaces the body of simulate_image_source() with a callback that renders
// the stereo pair of each camera frame; write_sequence() then writes the PNGs and marks the
// sequence "has_images": true. Declared in app/cmd_simulate.cpp.
#include "vifault/sim/simulate.hpp"

namespace vifault::app {

sim::ImageCallback simulate_image_source(const sim::SimulateConfig& cfg, const Sequence& seq,
                                         bool want_images);

sim::ImageCallback simulate_image_source(const sim::SimulateConfig& /*cfg*/,
                                         const Sequence& /*seq*/, bool want_images) {
  if (!want_images) return {};
  // TODO(render): build the renderer from cfg.render and seq.cam0/cam1 calibrations and return
  // [renderer](std::size_t i, TimeNs t_ns, const Pose& T_W_B, cv::Mat& left, cv::Mat& right)
  // { ... }  (left/right CV_8UC1 at the cameras' resolution). No images for now.
  return {};
}

}  // namespace vifault::app
