#pragma once
#include <cmath>
#include <cstdint>
#include <ctime>

namespace vifault {

/// Time stamps are int64 nanoseconds everywhere (as in EuRoC).
using TimeNs = std::int64_t;

constexpr double ns_to_s(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }
inline TimeNs s_to_ns(double t_s) { return static_cast<TimeNs>(std::llround(t_s * 1e9)); }

/// The calling thread's CPU time [ms] (POSIX CLOCK_THREAD_CPUTIME_ID): what a stage costs on one
/// core, without the time the scheduler gave to others.
inline double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace vifault
