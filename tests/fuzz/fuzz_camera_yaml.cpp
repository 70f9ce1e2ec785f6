// libFuzzer harness: the camera sensor.yaml reader (mav0/cam0/sensor.yaml).
#include "fuzz_util.hpp"
#include "vifault/core/sequence.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("cam_sensor.yaml");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_camera_sensor_yaml(p); });
  return 0;
}
