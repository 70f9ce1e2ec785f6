#pragma once
// Fault windows: where each fault of a plan acts on the nominal camera and IMU streams.
#include <cstdint>
#include <string>
#include <vector>

#include "vifault/core/time.hpp"

namespace vifault::faults {

struct FaultPlan;

/// A fault window resolved on the nominal streams: camera faults cover frames [first, last),
/// IMU faults cover samples [first, last); t_start_ns is the time the fault starts (used by
/// ramps), t_end_ns the time just after its window.
struct ResolvedWindow {
  std::int64_t first = 0;
  std::int64_t last = 0;
  TimeNs t_start_ns = 0;
  TimeNs t_end_ns = 0;
  bool contains(std::int64_t i) const { return i >= first && i < last; }
};

/// Resolves every fault's window on the nominal camera and IMU time lists; throws one
/// InputError naming the fault id and key of every window outside the sequence.
std::vector<ResolvedWindow> resolve_windows(const FaultPlan& plan,
                                            const std::vector<TimeNs>& cam_t_ns,
                                            const std::vector<TimeNs>& imu_t_ns,
                                            const std::string& source = "fault plan");

}  // namespace vifault::faults
