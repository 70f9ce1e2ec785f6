// libFuzzer harness: estimator files (app::parse_estimator on any JSON; the JSON syntax itself
// through load_json_file, as load_estimator reads it).
#include "fuzz_util.hpp"
#include "vifault/app/estimator.hpp"
#include "vifault/core/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("estimator.json");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] {
    (void)vifault::app::parse_estimator(vifault::load_json_file(p), p.string());
  });
  return 0;
}
