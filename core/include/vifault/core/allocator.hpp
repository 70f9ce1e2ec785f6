#pragma once
// Process-wide allocator tuning for long-running estimation loops.

namespace vifault {

/// With glibc, keeps freed heap memory for reuse instead of returning it to the kernel: the
/// filter's covariance (over 128 kB with SLAM landmarks) is reallocated whenever a clone or a
/// landmark enters or leaves the state, and glibc's defaults map and unmap it each time
/// (page faults were about 15 % of the filter's time per frame). Call once at the start of
/// a program; a no-op elsewhere. Does not change any result.
void tune_allocator_for_filtering();

}  // namespace vifault
