#include "loss_monitor.hpp"

namespace vifault::vio {

void LossMonitor::reset(TimeNs t_ns) {
  t_init_ns_ = t_ns;
  gates_.clear();
  blind_ = false;
  vision_seen_ = false;
}

bool LossMonitor::inconsistent(FrameHealth& h, double speed_m_s) {
  if (!opt_.enabled) return false;
  // The share of the gates' rejections over the last after_s (since the start, at most).
  const int judged = h.n_used + h.n_gated + h.n_slam_used + h.n_slam_gated;
  gates_.push_back({h.t_ns, h.n_gated + h.n_slam_gated, judged});
  while (!gates_.empty() && ns_to_s(h.t_ns - gates_.front().t_ns) > opt_.after_s)
    gates_.pop_front();
  int gated = 0, tested = 0;
  for (const GateCount& g : gates_) {
    gated += g.gated;
    tested += g.tested;
  }
  const bool span = ns_to_s(h.t_ns - t_init_ns_) >= opt_.after_s;
  const bool no_updates =
      span && tested >= opt_.min_tested && gated >= opt_.gated_share * tested;
  const bool too_fast = !(speed_m_s <= opt_.max_speed_m_s);
  if (no_updates || too_fast || (h.flags & kFlagDiverged)) {
    // A loss already declared blind is the same loss, not a second one.
    if (!blind_) h.flags |= kFlagLost;
    blind_ = false;
    return true;
  }
  if (h.n_obs > 0) {
    last_seen_t_ns_ = h.t_ns;
    vision_seen_ = true;
  }
  if (blind_) {
    // Back when this frame's gates accept most of what they judge.
    const int accepted = h.n_used + h.n_slam_used;
    if (accepted > 0 && judged - accepted < opt_.gated_share * judged) {
      blind_ = false;
      h.flags |= kFlagRecovered;
    } else {
      h.mode = Mode::kLost;
    }
    return false;
  }
  // Vision lost: frames had features since the (re-)initialization, none for after_s
  // (features judged alone would not do: at rest the updates come in batches 0.45 s apart).
  if (vision_seen_ && ns_to_s(h.t_ns - last_seen_t_ns_) >= opt_.after_s) {
    blind_ = true;
    h.flags |= kFlagLost;
    h.mode = Mode::kLost;
  }
  return false;
}

}  // namespace vifault::vio
