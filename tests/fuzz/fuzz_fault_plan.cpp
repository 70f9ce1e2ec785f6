// libFuzzer harness: fault plans (parse_fault_plan, then resolve_windows on a 3 s sequence:
// 61 frames at 20 Hz and 601 IMU samples at 200 Hz). An accepted plan's effective JSON must
// parse again.
#include <cstdlib>
#include <vector>

#include "fuzz_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/faults/plan.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto times = [](int n, vifault::TimeNs dt) {
    std::vector<vifault::TimeNs> t;
    for (int i = 0; i < n; ++i) t.push_back(1403715273000000000LL + i * dt);
    return t;
  };
  static const std::vector<vifault::TimeNs> cam = times(61, 50000000), imu = times(601, 5000000);
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::Json j = vifault::parse_json_text(vifault::fuzz::as_text(data, size), "plan.json");
    const auto plan = vifault::faults::parse_fault_plan(j, "plan.json");
    try {
      (void)vifault::faults::parse_fault_plan(vifault::faults::to_json(plan), "effective plan");
    } catch (const vifault::InputError&) {
      std::abort();  // the effective plan of an accepted plan must parse again
    }
    (void)vifault::faults::resolve_windows(plan, cam, imu, "plan.json");
  });
  return 0;
}
