// libFuzzer harness: the EuRoC ground-truth CSV reader (state_groundtruth_estimate0/data.csv).
#include "fuzz_util.hpp"
#include "vifault/core/sequence.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("gt.csv");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_groundtruth_csv(p); });
  return 0;
}
