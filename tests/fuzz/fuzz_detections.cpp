// libFuzzer harness: detection logs (metrics::parse_detections, the detections.csv a run or an
// estimator writes and `vifault eval --detections` reads).
#include "fuzz_util.hpp"
#include "vifault/metrics/detection.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    (void)vifault::metrics::parse_detections(vifault::fuzz::as_text(data, size), "detections.csv");
  });
  return 0;
}
