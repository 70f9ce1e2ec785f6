// libFuzzer harness: the EuRoC IMU CSV reader (mav0/imu0/data.csv).
#include "fuzz_util.hpp"
#include "vifault/core/sequence.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("imu.csv");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_imu_csv(p); });
  return 0;
}
