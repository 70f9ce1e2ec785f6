// libFuzzer harness: JSON text -> parse_json_text -> SimulateConfig::from_json (the strict
// JsonReader). An accepted config must round-trip through to_json().
#include <cstdlib>

#include "fuzz_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/sim/simulate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::Json j = vifault::parse_json_text(vifault::fuzz::as_text(data, size), "fuzz.json");
    const auto c = vifault::sim::SimulateConfig::from_json(j, "fuzz.json");
    try {
      (void)vifault::sim::SimulateConfig::from_json(c.to_json(), "effective config");
    } catch (const vifault::InputError&) {
      std::abort();  // the effective config of an accepted config must parse again
    }
  });
  return 0;
}
