// Fault windows on the nominal streams (docs/faults.md, "Windows").
#include "vifault/faults/window.hpp"

#include <algorithm>
#include <limits>

#include "fault_descriptor.hpp"
#include "vifault/core/error.hpp"

namespace vifault::faults {

std::vector<ResolvedWindow> resolve_windows(const FaultPlan& plan,
                                            const std::vector<TimeNs>& cam_t_ns,
                                            const std::vector<TimeNs>& imu_t_ns,
                                            const std::string& source) {
  Problems p;
  std::vector<ResolvedWindow> out;
  TimeNs t0 = 0;
  if (!cam_t_ns.empty() && !imu_t_ns.empty()) {
    t0 = std::min(cam_t_ns.front(), imu_t_ns.front());
  } else if (!cam_t_ns.empty()) {
    t0 = cam_t_ns.front();
  } else if (!imu_t_ns.empty()) {
    t0 = imu_t_ns.front();
  }
  for (std::size_t k = 0; k < plan.faults.size(); ++k) {
    const FaultSpec& f = plan.faults[k];
    const bool camera = f.is_camera();
    const std::vector<TimeNs>& t = camera ? cam_t_ns : imu_t_ns;
    const char* unit = camera ? "frame" : "sample";
    const std::string where = source + ": fault '" + f.id + "': key 'faults[" + std::to_string(k) + "].";
    const auto n = static_cast<std::int64_t>(t.size());
    ResolvedWindow w;
    p.run([&] {
      if (n == 0)
        throw InputError(where + "type': the sequence has no " + (camera ? "camera frames" : "IMU samples"));
      auto lower = [&](TimeNs x) {
        return static_cast<std::int64_t>(std::lower_bound(t.begin(), t.end(), x) - t.begin());
      };
      const TimeNs t_last = t.back();
      if (f.start.kind == FaultStart::Kind::kTime) {
        // A start beyond the int64 ns range is outside any sequence (checked before converting).
        const bool huge = !(f.start.time_s < 1e9);
        w.t_start_ns = huge ? t_last + 1 : t0 + s_to_ns(f.start.time_s);
        w.first = lower(w.t_start_ns);
        if (w.first >= n)
          throw InputError(where + "start.time_s': " + std::to_string(f.start.time_s) +
                           " s is after the last " + unit + " (at " +
                           std::to_string(ns_to_s(t_last - t0)) + " s), outside the sequence");
      } else {
        w.first = f.start.index;
        if (w.first >= n)
          throw InputError(where + "start." + unit + "': " + unit + " " + std::to_string(w.first) +
                           " is outside the sequence (" + unit + "s 0.." + std::to_string(n - 1) + ")");
        w.t_start_ns = t[static_cast<std::size_t>(w.first)];
      }
      switch (f.duration.kind) {
        case FaultDuration::Kind::kFrames:
        case FaultDuration::Kind::kSamples: {
          // A count near 2^63 would overflow first + count: it ends after any sequence.
          const bool overflow = f.duration.count > std::numeric_limits<std::int64_t>::max() - w.first;
          w.last = overflow ? n + 1 : w.first + f.duration.count;
          if (w.last > n)
            throw InputError(where + "duration." + unit + "s': the window ends at " + unit + " " +
                             (overflow ? std::to_string(w.first) + " + " + std::to_string(f.duration.count - 1)
                                       : std::to_string(w.last - 1)) +
                             ", after the last " + unit + " (" +
                             std::to_string(n - 1) + "); use \"end\" or a shorter duration");
          w.t_end_ns = w.last < n ? t[static_cast<std::size_t>(w.last)] : t_last + 1;
          break;
        }
        case FaultDuration::Kind::kTime:
          w.t_end_ns = f.duration.time_s < 1e9 ? w.t_start_ns + s_to_ns(f.duration.time_s)
                                                : t_last + 2;  // beyond any sequence
          if (w.t_end_ns - 1 > t_last)
            throw InputError(where + "duration.time_s': the window ends at " +
                             std::to_string(ns_to_s(w.t_end_ns - t0)) + " s, after the last " +
                             unit + " (at " + std::to_string(ns_to_s(t_last - t0)) +
                             " s); use \"end\" or a shorter duration");
          w.last = lower(w.t_end_ns);
          break;
        case FaultDuration::Kind::kEnd:
          w.last = n;
          w.t_end_ns = t_last + 1;
          break;
      }
    });
    out.push_back(w);
  }
  p.throw_if_any(source);
  return out;
}

}  // namespace vifault::faults
