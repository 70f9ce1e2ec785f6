// libFuzzer harness: fault event logs (metrics::parse_fault_windows, the --faults of eval).
#include "fuzz_util.hpp"
#include "vifault/metrics/fault_windows.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    (void)vifault::metrics::parse_fault_windows(vifault::fuzz::as_text(data, size), "events.csv");
  });
  return 0;
}
