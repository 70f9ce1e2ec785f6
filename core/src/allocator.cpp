#include "vifault/core/allocator.hpp"

#include <cstdlib>  // defines __GLIBC__ with glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vifault {

void tune_allocator_for_filtering() {
#if defined(__GLIBC__)
  // Blocks up to 32 MiB come from the heap (not mmap), and its top is trimmed only above
  // 256 MiB of free memory.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

}  // namespace vifault
