// libFuzzer harness: TUM trajectory files, through read_trajectory (which detects TUM or a
// EuRoC ground-truth CSV from the content) and read_tum directly.
#include "fuzz_util.hpp"
#include "vifault/core/sequence.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("traj.tum");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_trajectory(p); });
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_tum(p); });
  return 0;
}
