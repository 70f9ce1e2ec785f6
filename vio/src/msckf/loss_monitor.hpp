#pragma once
// The filter's self-monitoring as one unit: after each frame's updates, whether the filter is
// lost (LossOptions, MsckfConfig::recover and lost_* documented there).
//   - Inconsistent: over the last after_s the chi-square gates rejected at least gated_share
//     of the at least min_tested features and landmarks they judged, the speed exceeds
//     max_speed_m_s, or the filter diverged. The filter must drop its state and re-initialize.
//   - Blind: frames had features since the (re-)initialization, none for after_s. The filter
//     dead-reckons on the IMU (mode kLost) until the gates accept features again
//     (kFlagRecovered).
#include <deque>

#include "vifault/core/time.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/health.hpp"

namespace vifault::vio {

class LossMonitor {
 public:
  explicit LossMonitor(const LossOptions& o) : opt_(o) {}

  /// At every (re-)initialization at time t_ns.
  void reset(TimeNs t_ns);
  /// Judges the frame `h` (its update counts) at speed |v| [m/s]; flags kFlagLost and
  /// kFlagRecovered and sets mode kLost while blind. True: the filter is inconsistent and
  /// must re-initialize.
  bool inconsistent(FrameHealth& h, double speed_m_s);

 private:
  struct GateCount {
    TimeNs t_ns;
    int gated, tested;
  };
  LossOptions opt_;
  std::deque<GateCount> gates_;  ///< the gates' verdicts of the last after_s
  TimeNs t_init_ns_ = 0;         ///< time of the last (re-)initialization
  bool blind_ = false;           ///< vision lost: dead reckoning until features are accepted
  bool vision_seen_ = false;     ///< a frame had features since the (re-)initialization
  TimeNs last_seen_t_ns_ = 0;    ///< the last frame with features
};

}  // namespace vifault::vio
