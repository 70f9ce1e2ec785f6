// libFuzzer harness: metrics::parse_eval_options (the --config of vifault eval) and require_valid().
#include "fuzz_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/metrics/evaluate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::Json j = vifault::parse_json_text(vifault::fuzz::as_text(data, size), "eval.json");
    const auto o = vifault::metrics::parse_eval_options(j, "eval.json");
    vifault::metrics::require_valid(o, "eval.json");
    (void)vifault::metrics::to_json(o);
  });
  return 0;
}
