// libFuzzer harness: JSON text -> parse_json_text -> sim::parse_simulate_config (the strict
// JsonReader). An accepted config must round-trip through to_json().
#include <cstdlib>

#include "fuzz_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/sim/simulate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::Json j = vifault::parse_json_text(vifault::fuzz::as_text(data, size), "fuzz.json");
    const auto c = vifault::sim::parse_simulate_config(j, "fuzz.json");
    try {
      (void)vifault::sim::parse_simulate_config(to_json(c), "effective config");
    } catch (const vifault::InputError&) {
      std::abort();  // the effective config of an accepted config must parse again
    }
  });
  return 0;
}
