// libFuzzer harness: the --vio config of `vifault run` (app::load_run_config: frontend, msckf
// and feature_sim sections, strict keys and ranges).
#include "fuzz_util.hpp"
#include "vifault/app/run_pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("vio.json");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::app::load_run_config(p); });
  return 0;
}
